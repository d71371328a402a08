"""Contact: penalty forces with Coulomb friction."""
