"""Exception types shared across the package."""

__all__ = ["PFSurveyError", "InputError", "StageSkipped", "not_utf8"]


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


def not_utf8(data: bytes, exc: UnicodeDecodeError | None = None) -> str:
    """Why ``data`` is not UTF-8 text, in words a user can act on (``UTF-16?``)."""
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return "not UTF-8 text (UTF-16? it starts with a UTF-16 byte-order mark); save it as UTF-8"
    if b"\x00" in data[:4096]:
        return "not UTF-8 text (UTF-16? it holds NUL bytes); save it as UTF-8"
    if exc is None:
        try:
            data.decode("utf-8")
            return "not UTF-8 text"
        except UnicodeDecodeError as e:
            exc = e
    return (
        f"not UTF-8 text: invalid byte 0x{data[exc.start]:02x} at offset {exc.start}"
        " (Latin-1? Windows-1252?); save it as UTF-8"
    )
