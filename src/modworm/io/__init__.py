"""Reading user files safely and writing results atomically."""

from modworm.io._files import atomic_path, load_npy, load_npz, save_npz_atomic

__all__ = ["atomic_path", "load_npy", "load_npz", "save_npz_atomic"]
