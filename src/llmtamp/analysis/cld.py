"""Compact letter display that is correct by construction.

A letter is a clique of the "not significantly different" graph, so two items that differ never share
a letter. Starting from *all* maximal cliques covers every non-different pair (and every item), so each
such pair shares at least one letter. Redundant cliques are then dropped while that cover holds, and
the rest are lettered a, b, ... in the order of their best member, so the best performer gets "a".
"""

from __future__ import annotations

import string
from itertools import combinations
from typing import Hashable, Iterable, Sequence, TypeVar

T = TypeVar("T", bound=Hashable)
ALPHABET = string.ascii_lowercase + string.ascii_uppercase


def letter_name(index: int) -> str:
    """a..z, A..Z, then a1, b1, ... (names stay unique however many letters are needed)."""
    if index < len(ALPHABET):
        return ALPHABET[index]
    return f"{ALPHABET[index % len(ALPHABET)]}{index // len(ALPHABET)}"


def letters_text(names: Sequence[str]) -> str:
    """Display form: concatenated when every name is one character, else comma-separated."""
    return "".join(names) if all(len(n) == 1 for n in names) else ",".join(names)


def compact_letters(items: Sequence[T], different: Iterable[tuple[T, T]]) -> dict[T, list[str]]:
    """Letters per item; `items` ordered best first, `different` the significantly different pairs."""
    index = {item: i for i, item in enumerate(items)}
    if len(index) != len(items):
        raise ValueError("items must be distinct")
    n = len(items)
    differs: list[set[int]] = [set() for _ in range(n)]
    for x, y in different:
        if x not in index or y not in index:
            raise ValueError(f"pair ({x!r}, {y!r}) names an unknown item")
        if x != y:
            differs[index[x]].add(index[y])
            differs[index[y]].add(index[x])
    same = [set(range(n)) - differs[i] - {i} for i in range(n)]
    cliques = sorted(tuple(sorted(c)) for c in _maximal_cliques(same))
    kept = _drop_redundant(cliques)
    out: dict[T, list[str]] = {item: [] for item in items}
    for k, clique in enumerate(kept):
        for i in clique:
            out[items[i]].append(letter_name(k))
    return out


def _maximal_cliques(adjacent: list[set[int]]) -> list[set[int]]:
    """Bron-Kerbosch with pivoting (iterative); isolated vertices come out as singleton cliques."""
    found: list[set[int]] = []
    stack: list[tuple[set[int], set[int], set[int]]] = [(set(), set(range(len(adjacent))), set())]
    while stack:
        r, p, x = stack.pop()
        if not p and not x:
            found.append(r)
            continue
        pivot = max(p | x, key=lambda u: len(adjacent[u] & p))
        for v in sorted(p - adjacent[pivot]):
            stack.append((r | {v}, p & adjacent[v], x & adjacent[v]))
            p = p - {v}
            x = x | {v}
    return found


def _drop_redundant(cliques: list[tuple[int, ...]]) -> list[tuple[int, ...]]:
    """Remove cliques (worst first) whose every item and pair another kept clique still covers."""
    def units(clique: tuple[int, ...]) -> list[tuple[int, ...]]:
        return [(i,) for i in clique] + list(combinations(clique, 2))

    count: dict[tuple[int, ...], int] = {}
    for c in cliques:
        for u in units(c):
            count[u] = count.get(u, 0) + 1
    kept = list(cliques)
    for c in reversed(cliques):
        if all(count[u] > 1 for u in units(c)):
            kept.remove(c)
            for u in units(c):
                count[u] -= 1
    return kept
