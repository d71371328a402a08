"""Scene configuration: strict schema, YAML loading with fragments and overrides, hashing.

Importing this package never imports Taichi.
"""

from .loader import LoadedScene, load_config, load_config_text, validate  # noqa: F401
from .schema import Scene  # noqa: F401
