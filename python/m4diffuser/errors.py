"""The exception tree of m4diffuser: everything derives from :class:`M4DError`."""

from m4diffuser._core import ConfigError, EpisodeError, M4DError, RenderError


class ActionError(M4DError, ValueError):
    """An action of the wrong shape or dtype, or holding NaN or infinite values."""


__all__ = ["M4DError", "ConfigError", "RenderError", "EpisodeError", "ActionError"]
