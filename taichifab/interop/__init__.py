"""Interoperability with LS-DYNA and OpenRadioss: the keyword deck of a scene (deck.py) and the
fixed-width card formatter it writes with (keyword_format.py)."""
