"""Suggestions for a name that is not found: a parameter, an output column, an option's value.

A name is matched, in this order, against the known names ignoring case (``V`` -> ``v``),
against their spellings (``mu_`` -> ``mu``) and then against the words of their
descriptions (``mass`` -> ``m``, "total vehicle mass"), so a user who knows the quantity but
not the symbol is still led to it.
"""

from __future__ import annotations

import difflib
import re

_WORD = re.compile(r"[a-z]+")
#: Where the head of a description ("total vehicle mass") ends and its qualifiers begin.
_QUALIFIER = re.compile(r",| \(| of | on | about | to | at | per | in | from | along | above | between | with | by ")


def _words(text: str) -> list[str]:
    return [w[:-1] if len(w) > 3 and w.endswith("s") else w for w in _WORD.findall(text.lower())]


def _close(name, known, descriptions, n) -> tuple[list[str], bool]:
    """(names, whether they were found by their descriptions).

    Of the names found by description, those matching the most words of ``name`` come
    first, and a word in the head of a description ("mass" in "total vehicle mass, sprung
    and unsprung") beats one in its qualifiers ("... about the centre of mass"): only the
    best of them are offered.
    """
    name, known = str(name), list(known)
    same_case = [k for k in known if k.lower() == name.lower()]
    if same_case:
        return same_case[:n], False
    spelled = difflib.get_close_matches(name, known, n=n)
    if spelled:
        return spelled, False
    lower = {k.lower(): k for k in known}
    spelled = [lower[k] for k in difflib.get_close_matches(name.lower(), list(lower), n=n)]
    if spelled or not descriptions:
        return spelled, False
    wanted = {w for w in _words(name.replace("_", " ")) if len(w) >= 3}
    scored = []
    for k in known:
        text = descriptions.get(k, "")
        head = _words(_QUALIFIER.split(text.lower(), maxsplit=1)[0])
        hits = len(wanted & set(_words(text)))
        if hits:
            place = 0 if head and head[-1] in wanted else 1 if wanted & set(head) else 2
            scored.append(((-hits, place), k))
    if not scored:
        return [], False
    best = min(score for score, _ in scored)
    return [k for score, k in scored if score == best][:n], True


def did_you_mean(name, known, descriptions: dict[str, str] | None = None, listing: str = "") -> str:
    """``; did you mean 'm' (total vehicle mass, sprung and unsprung)?``, or ``; see LISTING`` without a match.

    A name found by its description is shown with it.
    """
    close, by_description = _close(name, known, descriptions, 3)
    if not close:
        return f"; see {listing}" if listing else ""
    shown = [f"{c!r}" + (f" ({descriptions[c]})" if by_description and descriptions.get(c) else "") for c in close]
    return "; did you mean " + (shown[0] if len(shown) == 1 else ", ".join(shown[:-1]) + " or " + shown[-1]) + "?"
