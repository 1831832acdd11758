"""m4diffuser: the simulated DARKO mobile manipulator from Python.

The environments, controllers and policies are implemented in Rust; this package is the
Python face of them (``m4diffuser._core``).
"""

from m4diffuser._core import __version__, scenes

__all__ = ["__version__", "scenes"]
