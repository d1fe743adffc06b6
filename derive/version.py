"""The package version (a leaf module: the emitted banners quote it)."""
__version__ = "0.1.0"
