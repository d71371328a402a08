"""Interoperability with LS-DYNA and OpenRadioss: the keyword deck of a scene (deck.py), the
fixed-width card formatter it writes with (keyword_format.py), a target read from a deck
(import_deck.py), and what both sides agree on (conventions.py)."""
