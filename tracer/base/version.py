"""The tracer's version (written into every render's parameters and a study's provenance)."""
__version__ = "0.1.0"
