"""Writers of the sampled stream: CSV, NPZ, Parquet, a ROS 2 bag (MCAP), chosen by the file's
extension.

Every writer consumes the stream chunk by chunk (memory bounded whatever the length) and
writes atomically: into a temporary file beside the target, renamed over it only when the
whole stream is written. A failed or interrupted run leaves no partial file; one killed
outright (SIGKILL, a power cut) leaves its temporary file, named ``.NAME.PID.*.part`` (or a
``.NAME.PID.*.npz`` or ``.bag`` directory), and the next write to NAME removes those whose process is
gone. A target that is a symbolic link is written through (the file it points to is
replaced), never replaced by a file.
"""

from __future__ import annotations

import contextlib
import glob
import itertools
import os
import shutil
import tempfile
import zipfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scaractl.errors import FileAccessError, ScaraError
from scaractl.motion.sampler import COLUMNS, UNITS

if TYPE_CHECKING:
    import pyarrow as pa     # imported where a stream is written: check needs no pyarrow

FORMATS = (".csv", ".npz", ".parquet", ".mcap")


def _unit(column: str) -> str:
    """A column's unit; the digital outputs' ``do<n>`` (0 = OFF, 1 = ON) have none."""
    return UNITS.get(column, "")


def _type(column: str) -> pa.DataType:
    import pyarrow as pa

    if column in ("segment", "line"):
        return pa.int64()
    return pa.int8() if column.startswith("do") or column == "shaped" else pa.float64()


def _schema(names=COLUMNS) -> pa.Schema:
    import pyarrow as pa

    """The stream's columns: the contract's, then the outputs' (``do1``, ...)."""
    fields = [pa.field(c, _type(c), metadata={"unit": _unit(c)}) for c in names]
    return pa.schema(fields, metadata={"units": ",".join(f"{c}={_unit(c)}" for c in names)})


def _table(columns: dict[str, np.ndarray], schema: pa.Schema) -> pa.Table:
    import pyarrow as pa

    return pa.Table.from_arrays([pa.array(columns[c]) for c in schema.names], schema=schema)


def _with_names(chunks) -> tuple[tuple[str, ...], Iterator]:
    """The columns of a stream (its first chunk's) and the chunks, that one included."""
    chunks = iter(chunks)
    first = next(chunks, None)
    if first is None:
        return COLUMNS, iter(())
    return tuple(first), itertools.chain([first], chunks)


def through_link(path: str | Path) -> Path:
    """The file a symbolic link ``path`` points to (``path`` itself if it is no link)."""
    return Path(os.path.realpath(path)) if Path(path).is_symlink() else Path(path)


def _temp_prefix(path: Path, pid: int | None = None) -> str:
    """The name the temporary files of ``path`` start with: ``.NAME.PID.``."""
    return f".{path.name}.{os.getpid() if pid is None else pid}."


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return pid > 0      # another user's process, or no such number
    return True


def remove_stale(path: Path) -> list[Path]:
    """Remove what killed writers of ``path`` left beside it (their process is gone)."""
    removed = []
    directory = path.parent if str(path.parent) else Path(".")
    for leftover in directory.glob(f".{glob.escape(path.name)}.*.*"):
        pid = leftover.name[len(path.name) + 2:].split(".", 1)[0]
        if not (pid.isdigit() and leftover.name.endswith((".part", ".npz", ".bag"))) or _alive(int(pid)):
            continue
        with contextlib.suppress(OSError):
            if leftover.is_dir() and not leftover.is_symlink():
                shutil.rmtree(leftover)
            else:
                leftover.unlink()
            removed.append(leftover)
    return removed


def check_output(path: str | Path, *inputs: str | Path | None) -> None:
    """Refuse an output path that is one of the command's input files (the program, the
    robot file): writing the stream would destroy it."""
    target = Path(os.path.realpath(path))
    for source in inputs:
        if source is None:
            continue
        same = (os.path.samefile(source, target) if target.exists() and Path(source).exists()
                else Path(os.path.realpath(source)) == target)
        if same:
            raise FileAccessError(f"cannot write {path}: it is the input file {source}; "
                                  "choose another output name")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path``; renamed to it on success, removed on any error.
    A symbolic link ``path`` is written through: the file it points to is replaced."""
    path = through_link(path)
    directory = path.parent if str(path.parent) else Path(".")
    remove_stale(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path), suffix=".part", dir=directory)
    except OSError as error:
        raise FileAccessError(f"cannot write {path}: {error.strerror or error}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)      # mkstemp's 0600 would stay on the output
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    except OSError as error:
        tmp_path.unlink(missing_ok=True)
        raise FileAccessError(f"cannot write {path}: {error.strerror or error}") from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def check_format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ScaraError(f"cannot tell the format of {path}: use one of {', '.join(FORMATS)}")
    return suffix


def write_stream(chunks: Iterable[dict[str, np.ndarray]], path: str | Path,
                 rows: int | None = None) -> int:
    """Write column chunks to ``path`` (format by extension). Returns the number of rows.

    ``rows``: the total row count, needed in advance by the NPZ writer. A bag's arm and start
    stamp come with ``path`` (:class:`scaractl.output.rosbag.BagTarget`).
    """
    suffix = check_format(Path(path))      # the format of the name given, a link's too
    target, path = path, through_link(path)
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            return _write_csv(chunks, tmp)
        if suffix == ".parquet":
            return _write_parquet(chunks, tmp)
        if suffix == ".mcap":
            from scaractl.output.rosbag import write_bag

            return write_bag(chunks, tmp, path, target, _temp_prefix(path))
        return _write_npz(chunks, tmp, rows, path)


def _write_csv(chunks, tmp: Path) -> int:
    """The contract's header line, unquoted, then the rows (pyarrow's vectorized writer)."""
    import pyarrow.csv as pacsv

    n = 0
    names, chunks = _with_names(chunks)
    schema = _schema(names)
    with open(tmp, "wb") as f:
        f.write((",".join(names) + "\n").encode())
        options = pacsv.WriteOptions(include_header=False, quoting_style="none")
        with pacsv.CSVWriter(f, schema, write_options=options) as writer:
            for cols in chunks:
                writer.write_table(_table(cols, schema))
                n += len(cols["t"])
    return n


def _write_parquet(chunks, tmp: Path) -> int:
    import pyarrow.parquet as pq

    n = 0
    names, chunks = _with_names(chunks)
    schema = _schema(names)
    with pq.ParquetWriter(str(tmp), schema, compression="zstd") as writer:
        for cols in chunks:
            writer.write_table(_table(cols, schema))
            n += len(cols["t"])
    return n


def _write_npz(chunks, tmp: Path, rows: int | None, path: Path) -> int:
    """One .npy per column, appended to chunk by chunk, then zipped: memory stays bounded
    (plain writes, no memory maps, whose pages would count as the process's own).
    ``rows``: the row count, if known in advance; else the headers, of a fixed length, are
    written again with it at the end (a stream made block by block)."""
    with tempfile.TemporaryDirectory(dir=tmp.parent, prefix=_temp_prefix(path),
                                     suffix=".npz") as work:
        files, dtypes, n = {}, {}, 0
        names, chunks = _with_names(chunks)
        try:
            for cols in chunks:
                if not files:
                    for c in names:
                        f = files[c] = open(os.path.join(work, c + ".npy"), "wb")
                        dtypes[c] = cols[c].dtype
                        f.write(_npy_header(dtypes[c], rows or 0))
                for c in names:
                    files[c].write(np.ascontiguousarray(cols[c]).data)
                n += len(cols["t"])
            if rows is None:
                for c, f in files.items():
                    f.seek(0)
                    f.write(_npy_header(dtypes[c], n))
        finally:
            for f in files.values():
                f.close()
        if rows is not None and n != rows:
            raise ValueError(f"the stream had {n} rows where {rows} were announced")
        units = np.array([f"{c}={_unit(c)}" for c in names])
        np.save(os.path.join(work, "units.npy"), units)
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as z:
            for c in (*names, "units"):
                z.write(os.path.join(work, c + ".npy"), arcname=c + ".npy")
    return n


#: Bytes of an .npy header as :func:`_npy_header` writes it (a multiple of 64, room for any
#: row count).
NPY_HEADER = 128


def _npy_header(dtype: np.dtype, rows: int) -> bytes:
    """The header of a one-dimensional .npy file (format 2.0) of ``rows`` values of ``dtype``,
    padded to :data:`NPY_HEADER` bytes whatever ``rows`` is, so it can be written again."""
    text = repr({"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)),
                 "fortran_order": False, "shape": (int(rows),)})
    size = NPY_HEADER - 12
    return (b"\x93NUMPY\x02\x00" + size.to_bytes(4, "little")
            + text.encode("latin1").ljust(size - 1) + b"\n")
