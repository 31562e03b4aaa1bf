"""Exception types shared across the package."""

__all__ = ["PFSurveyError", "InputError", "StageSkipped"]


class PFSurveyError(Exception):
    """Base class for errors a user should see as a one-line message."""


class InputError(PFSurveyError):
    """Bad input data: the message names the file (and line where there is one)."""

    def __init__(self, path, problem: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.problem = problem
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


class StageSkipped(PFSurveyError):
    """A stage does not apply to this input (e.g. a walk without WiFi); not a failure."""
