"""The language's LALR parser (``scaractl/grammar/scaractl.lark``), built once per process,
its tables cached (:func:`scaractl.cache.lalr_parser`)."""

from __future__ import annotations

import functools
from importlib import resources

from lark import Lark

from scaractl.cache import lalr_parser


@functools.lru_cache(maxsize=1)
def grammar() -> Lark:
    """The language's LALR parser, built once per process."""
    text = resources.files("scaractl").joinpath("grammar/scaractl.lark").read_text("utf-8")
    return lalr_parser(text, propagate_positions=True, start=["program", "line"],
                       maybe_placeholders=False)
