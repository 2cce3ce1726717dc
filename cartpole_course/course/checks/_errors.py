"""The failures a check raises: below everything else of the checkers (both _core and _block raise them)."""

__all__ = ["CheckFailed", "NotAttempted"]


class CheckFailed(AssertionError):
    """A check did not pass. The message says what was expected, what came back, and a hint."""


class NotAttempted(CheckFailed):
    """The exercise's stub is still in place (it raised NotImplementedError)."""
