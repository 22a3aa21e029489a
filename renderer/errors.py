"""Errors a user can cause, reported as one line and exit status 1."""


class RenderError(Exception):
    """A problem with the input or the request, explained in one line."""


class OptionError(RenderError):
    """A bad option value or options that cannot go together: a usage error (exit status
    2), found before any work is done."""


class InertOption(OptionError):
    """An option that the others given with it make do nothing (SPEC §3, §8: never silently
    ignored). ``option`` is its name: a batch manifest leaves it out of the jobs of a product
    axis where it does nothing, and refuses it only where it does nothing in every job."""

    def __init__(self, option: str, message: str):
        super().__init__(message)
        self.option = option


class SceneError(RenderError):
    """A scene file that cannot be read or makes no sense."""

    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem


class WorkLimitError(RenderError):
    """A hidden-surface backend gave up on a scene too large or too tangled for it: the
    message says how far it went and what to use instead."""


class RenderWarning(UserWarning):
    """Something the user asked for was done differently, or looks like a mistake; the
    render goes on and the warning says what happened."""
