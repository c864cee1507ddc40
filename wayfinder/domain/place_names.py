"""Destinations by name: streets and points of interest, matched forgiving of case, accents and punctuation
(Unicode NFKD without combining marks, casefolded), then by words ("Casino" finds "Place du Casino"), then by
spelling word by word (difflib: "boulevard des moulin" finds "Boulevard des Moulins", but "gare de monaco" does
not find "Mairie de Monaco": every word must be close). Of several places with the chosen name, the one nearest
the origin wins."""

from __future__ import annotations

import difflib
import re
import unicodedata
from dataclasses import dataclass

import numpy as np

from wayfinder.domain.walk_graph import WalkGraph, haversine_m

STOPWORDS = frozenset({"de", "du", "des", "la", "le", "les", "l", "d", "the", "of", "der", "die", "das"})
CLOSE_MATCH_CUTOFF = 0.8
_NOT_WORD = re.compile(r"[\W_]+")


def normalize(text: str) -> str:
    """Lower case, no accents, words separated by single spaces: "Place d'Armes" -> "place d armes"."""
    decomposed = unicodedata.normalize("NFKD", text)
    plain = "".join(c for c in decomposed if not unicodedata.combining(c)).casefold()
    return _NOT_WORD.sub(" ", plain).strip()


def _words(normalized: str) -> frozenset[str]:
    return frozenset(normalized.split()) - STOPWORDS or frozenset(normalized.split())


@dataclass(frozen=True)
class NameMatch:
    name: str  # as mapped
    kind: str  # "street" or the point of interest's tag ("amenity=cafe")
    lat_deg: float
    lon_deg: float
    distance_m: float  # from the `near` point, NaN without one


class NameIndex:
    def __init__(self, graph: WalkGraph) -> None:
        self.graph = graph
        places = graph.places
        order = np.argsort(places["name"], kind="stable")
        ids, starts = np.unique(places["name"][order], return_index=True)
        self._rows: dict[str, list[np.ndarray]] = {}
        self._display: dict[str, str] = {}
        for string_id, rows in zip(ids, np.split(order, starts[1:]) if len(order) else [], strict=True):
            key = normalize(graph.text(string_id))
            if key:
                self._rows.setdefault(key, []).append(rows)
                self._display.setdefault(key, graph.text(string_id))
        self._words = {key: _words(key) for key in self._rows}
        self._vocabulary = sorted(set().union(*self._words.values()))

    def __len__(self) -> int:
        return len(self._rows)

    def _key(self, query: str) -> str | None:
        wanted = normalize(query)
        if not wanted:
            return None
        if wanted in self._rows:
            return wanted
        words = _words(wanted)
        containing = [k for k, w in self._words.items() if words <= w]
        if not containing:
            close = [
                {w, *difflib.get_close_matches(w, self._vocabulary, n=5, cutoff=CLOSE_MATCH_CUTOFF)} for w in words
            ]
            containing = [k for k, w in self._words.items() if all(c & w for c in close)]
        if not containing:
            return None
        # the fewest extra words, then the closest spelling, then the shortest name
        return min(
            containing,
            key=lambda k: (
                len(self._words[k]) - len(words),
                -difflib.SequenceMatcher(None, wanted, k).ratio(),
                len(k),
                k,
            ),
        )

    def matching(self, query: str, limit: int = 8) -> list[str]:
        """Mapped names with a word starting with each word of the query, shortest first (for a search box)."""
        wanted = _words(normalize(query)) if normalize(query) else frozenset()
        if not wanted:
            return []
        found = [k for k, words in self._words.items() if all(any(w.startswith(q) for w in words) for q in wanted)]
        return [self._display[k] for k in sorted(found, key=lambda k: (len(k), k))[:limit]]

    def suggestions(self, query: str, limit: int = 3) -> list[str]:
        """Mapped names that look like the query (for "did you mean")."""
        close = difflib.get_close_matches(normalize(query), self._rows, n=limit, cutoff=0.6)
        return [self._display[k] for k in close]

    def find(self, query: str, near: tuple[float, float] | None = None) -> NameMatch | None:
        """The place the query names, nearest `near` (lat, lon) when several share the name; None if none does."""
        key = self._key(query)
        if key is None:
            return None
        rows = np.concatenate(self._rows[key])
        places = self.graph.places[rows]
        if near is None:
            best, distance = 0, np.nan
        else:
            d = haversine_m(near[0], near[1], places["lat"], places["lon"])
            best = int(np.argmin(d))
            distance = float(d[best])
        place = places[best]
        return NameMatch(
            self.graph.text(place["name"]),
            self.graph.text(place["kind"]),
            float(place["lat"]),
            float(place["lon"]),
            distance,
        )
