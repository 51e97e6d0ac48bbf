"""modworm: modular whole-animal simulation of *C. elegans* (JAX)."""

__version__ = "0.1.0"
