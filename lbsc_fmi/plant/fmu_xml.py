"""The start tags of a modelDescription.xml's raw text, with their element paths and places.

fmpy's ``read_model_description`` (wrapped in :mod:`lbsc_fmi.plant.fmu_file`) is the one reader
of a model description. This is what it does not give: the places of tags in the text, for an
edit that changes a few attributes and leaves every other byte as it was
(:mod:`lbsc_fmi.export.bake`), and the few attributes fmpy's object model drops (the FMI 3.0
``providesDirectionalDerivatives`` flag, lbsc-fmi's own annotation). It assumes a
well-formed description (fmpy checks that); comments, CDATA and processing instructions are
skipped whole, so a commented-out element is never seen.
"""

from __future__ import annotations

import html
import re
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

__all__ = ["Tag", "decode", "encoding", "start_tags"]

# Markup of an FMI model description (no DOCTYPE internal subset)
_MARKUP = re.compile(
    r"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>|<!DOCTYPE[^>]*>"
    r"|</(?P<end>[^\s>]+)\s*>"
    r"|<(?P<start>[^\s/>!?]+)(?P<attrs>(?:\s+[^\s=/>]+\s*=\s*(?:\"[^\"]*\"|'[^']*'))*)\s*(?P<empty>/?)>",
    re.S,
)
_ATTRIBUTE = re.compile(r"([^\s=/>]+)\s*=\s*(?:\"([^\"]*)\"|'([^']*)')")
_ENCODING = re.compile(
    rb"""^(?:\xef\xbb\xbf)?<\?xml[^>]*?encoding\s*=\s*["']([A-Za-z0-9._-]+)["']"""
)


def encoding(xml: bytes) -> str:
    """The encoding the XML declaration names (UTF-8 without one)."""
    match = _ENCODING.match(xml)
    return match.group(1).decode("ascii") if match else "utf-8"


def decode(xml: bytes, errors: str = "strict") -> str:
    """``xml`` as text, in the encoding it declares (LookupError, UnicodeDecodeError)."""
    return xml.decode(encoding(xml), errors)


@dataclass(frozen=True, eq=False)
class Tag:
    """A start tag: ``path`` is the element names from the root to it, ``match`` its place
    (``match.group(0)`` the tag, ``match.group("attrs")`` its attribute text)."""

    path: tuple[str, ...]
    match: re.Match[str]
    parent: Tag | None

    @property
    def name(self) -> str:
        return self.path[-1]

    @cached_property
    def attributes(self) -> dict[str, str]:
        return {
            m[1]: html.unescape(m[2] if m[2] is not None else m[3])
            for m in _ATTRIBUTE.finditer(self.match.group("attrs"))
        }


def start_tags(text: str) -> Iterator[Tag]:
    """Every start tag of ``text``, in document order."""
    stack: list[Tag] = []
    for match in _MARKUP.finditer(text):
        if match.group("end") is not None:
            if stack:
                stack.pop()
            continue
        name = match.group("start")
        if name is None:
            continue
        parent = stack[-1] if stack else None
        tag = Tag((*parent.path, name) if parent else (name,), match, parent)
        yield tag
        if not match.group("empty"):
            stack.append(tag)
