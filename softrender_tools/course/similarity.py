"""How alike two submissions are: token fingerprints selected by winnowing (as MOSS does).

Schleimer, Wilkerson and Aiken, *Winnowing: local algorithms for document
fingerprinting* (SIGMOD 2003). The source is reduced to tokens with the
names, numbers and strings replaced by one placeholder each (renaming a
variable or changing a constant changes nothing), comments and blank lines
dropped. Every k consecutive tokens are hashed; in each window of ``w``
consecutive hashes the smallest is kept (the rightmost, if tied). Any run of
``w + k - 1`` tokens that two files share then yields at least one shared
fingerprint, whatever surrounds it.

What the handout gave every student (its stubs, the file around them) is
subtracted first: only what a student wrote can make two of them alike.
"""

from __future__ import annotations

import hashlib
import io
import keyword
import re
import tokenize

K, WINDOW = 8, 4
MIN_FINGERPRINTS = 4  # fewer than this (a stub, a one-line change): no similarity is claimed


def tokens(source: str) -> list[str]:
    """The normalised tokens of Python ``source`` (a rough split where it does not tokenize)."""
    out = []
    try:
        for t in tokenize.generate_tokens(io.StringIO(source).readline):
            if t.type in (tokenize.COMMENT, tokenize.NL, tokenize.ENCODING, tokenize.ENDMARKER):
                continue
            if t.type == tokenize.NAME:
                out.append(t.string if keyword.iskeyword(t.string) else "v")
            elif t.type == tokenize.NUMBER:
                out.append("0")
            elif t.type == tokenize.STRING:
                out.append("s")
            elif t.type == tokenize.NEWLINE:
                out.append(";")
            elif t.type == tokenize.INDENT:
                out.append("{")
            elif t.type == tokenize.DEDENT:
                out.append("}")
            else:
                out.append(t.string)
    except (tokenize.TokenError, IndentationError, SyntaxError):
        out = ["v" if re.match(r"[A-Za-z_]", w) and not keyword.iskeyword(w) else w
               for w in re.findall(r"[A-Za-z_]\w*|\d+(?:\.\d*)?|\S", source)]
    return out


def fingerprints(source: str, k: int = K, window: int = WINDOW) -> set[int]:
    """The winnowed fingerprints of ``source``: a set of 64-bit k-gram hashes."""
    toks = tokens(source)
    hashes = [int.from_bytes(hashlib.blake2b(" ".join(toks[i:i + k]).encode(), digest_size=8).digest(), "big")
              for i in range(len(toks) - k + 1)]
    if len(hashes) <= window:
        return set(hashes)
    chosen = set()
    for i in range(len(hashes) - window + 1):
        part = hashes[i:i + window]
        low = min(part)
        chosen.add(low)
    return chosen


def similarity(a: set[int], b: set[int]) -> float:
    """Shared fingerprints over the smaller set's (1: one contains the other); 0 when either is too small."""
    if len(a) < MIN_FINGERPRINTS or len(b) < MIN_FINGERPRINTS:
        return 0.0
    return len(a & b) / min(len(a), len(b))


def similar_pairs(prints: dict[str, set[int]], groups: dict[str, str], threshold: float) -> list[tuple]:
    """Pairs of students of one group (their algorithms) at or above ``threshold``: (score, a, b, group), highest first."""
    ids = sorted(prints)
    pairs = []
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            if groups[a] != groups[b]:
                continue
            s = similarity(prints[a], prints[b])
            if s >= threshold:
                pairs.append((s, a, b, groups[a]))
    return sorted(pairs, key=lambda p: (-p[0], p[1], p[2]))
