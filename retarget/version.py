"""The toolkit's version (one definition: the package metadata and the trajectory files read it here)."""

__version__ = "0.2.0"
