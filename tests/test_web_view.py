"""`scaractl view --web`: a real headless Chromium opens the address the command prints and
the recording's data reaches the page; the servers listen on loopback; Ctrl-C stops both."""

import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from browser import Browser, find_chromium, free_port
from scaractl.cli.main import app

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = ROOT / "programs/pick_and_place.scr"
#: The gRPC call through which the web viewer reads the recording.
READ_MESSAGES = "MessageProxyService/ReadMessages"


#: Commands started by a test: whatever a failing test leaves running is stopped after it.
STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def no_server_left_running():
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)      # the command stops its server group too
            proc.communicate(timeout=30)


def start_view(port: int, *extra: str) -> tuple[subprocess.Popen, str, str]:
    """The command running, the address it prints and what it printed before."""
    proc = subprocess.Popen([sys.executable, "-m", "scaractl.cli.main", "view", str(PROGRAM), "--web",
                             "--port", str(port), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    STARTED.append(proc)
    text = ""
    for line in proc.stdout:          # the address is printed once both ports are open
        text += line
        if "serving the web viewer at" in line:
            return proc, line.split(" at ", 1)[1].split()[0], text
    proc.wait()
    pytest.fail(f"view --web did not start: {text}")


def stop_view(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=30)
    return rest


def listening(port: int) -> set[str]:
    """Local addresses (hex, as /proc/net/tcp writes them) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            address, hexport = local.split(":")
            if state == "0A" and int(hexport, 16) == port:
                found.add(address)
    return found


@pytest.fixture(scope="module")
def recording_size(tmp_path_factory):
    path = tmp_path_factory.mktemp("web") / "pp.rrd"
    result = CliRunner().invoke(app, ["view", str(PROGRAM), "--save", str(path)])
    assert result.exit_code == 0, result.output
    return path.stat().st_size


def test_a_headless_browser_receives_the_recording(recording_size, tmp_path):
    chromium = find_chromium()
    if chromium is None:
        pytest.skip("no Chromium on this machine: `apt-get install chromium` (.ci/run does it)")
    port = free_port()
    proc, address, _ = start_view(port)
    browser = Browser(chromium)
    try:
        assert address.startswith(f"http://127.0.0.1:{port}/?url=")
        browser.call("Page.navigate", url=address)

        def data_bytes():
            return sum(n for url, n in browser.received.items() if READ_MESSAGES in url)

        arrived = browser.wait_until(lambda: data_bytes() >= 0.8 * recording_size, timeout=45)
        shot = browser.screenshot(tmp_path / "web_view.png")
    finally:
        browser.close()
        rest = stop_view(proc)
    failures = [m for m in browser.messages if "Data source failed" in m]
    assert arrived, (f"the page got {data_bytes()} bytes of a {recording_size}-byte recording; "
                     f"screenshot {shot}; console: {browser.messages[-5:]}")
    assert not failures, failures
    assert proc.returncode == 0 and "stopped" in rest


def test_it_listens_on_loopback_only_and_stops_on_ctrl_c():
    port = free_port()
    proc, address, _ = start_view(port)
    try:
        assert address == (f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"
                           f"{port + 1}%2Fproxy")
        if Path("/proc/net/tcp").exists():
            assert listening(port) == {"0100007F"} and listening(port + 1) == {"0100007F"}
    finally:
        rest = stop_view(proc)
    assert proc.returncode == 0 and "stopped" in rest
    if Path("/proc/net/tcp").exists():
        assert not listening(port) and not listening(port + 1)


def test_bind_elsewhere_warns():
    port = free_port()
    proc, address, before = start_view(port, "--bind", "0.0.0.0")
    rest = stop_view(proc)
    assert "warning: --bind 0.0.0.0" in before and "other machines" in before
    assert f":{port}/?url=" in address and "stopped" in rest
    assert proc.returncode == 0


def test_a_busy_port_is_a_clear_error():
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = subprocess.run([sys.executable, "-m", "scaractl.cli.main", "view", str(PROGRAM),
                                 "--web", "--port", str(port)], capture_output=True, text=True,
                                timeout=120)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"cannot listen on 127.0.0.1:{port}" in result.stderr and "--port" in result.stderr


def test_sigterm_stops_the_server_and_removes_its_files():
    def recordings():
        return set(Path(tempfile.gettempdir()).glob("scaractl-view-*"))

    before = recordings()
    port = free_port()
    proc, _, _ = start_view(port)
    mine = recordings() - before
    assert mine and all((d / "rerun.log").is_file() for d in mine)
    proc.send_signal(signal.SIGTERM)
    rest, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "stopped" in rest
    assert not any(d.exists() for d in mine)
    if Path("/proc/net/tcp").exists():
        assert not listening(port) and not listening(port + 1)
