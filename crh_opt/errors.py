"""Exceptions that the command line turns into one-line messages and exit status 2."""

from __future__ import annotations


class CrhError(Exception):
    """Base class of the toolkit's user-facing errors (bad input, bad options)."""


class ScenarioError(CrhError, ValueError):
    """A scenario file or dict is malformed.

    Parameters
    ----------
    field : str
        Path of the offending field, e.g. ``targets[3].alpha`` (empty for the whole file).
    problem : str
        What is wrong with it.
    source : str
        The file the scenario came from, if any.
    """

    def __init__(self, field: str, problem: str, source: str = "") -> None:
        self.field = field
        self.problem = problem
        self.source = source
        super().__init__(self._message())

    def _message(self) -> str:
        where = f"{self.source}: " if self.source else ""
        what = f"{self.field}: " if self.field else ""
        return f"{where}{what}{self.problem}"

    def with_source(self, source: str) -> ScenarioError:
        """Return a copy of this error that names ``source`` as the file.

        Parameters
        ----------
        source : str
            The file name to report.

        Returns
        -------
        ScenarioError
            The same error, with the file named.
        """
        return ScenarioError(self.field, self.problem, source)


class OptionError(CrhError, ValueError):
    """A solver, bound or command-line option is unknown or has a bad value."""


def is_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is Ctrl-C, or the error a compiled kernel raises in its place.

    A KeyboardInterrupt that arrives while a numba kernel calls back into Python comes out of
    the kernel as ``SystemError: ... returned a result with an exception set``, caused by the
    KeyboardInterrupt.

    Parameters
    ----------
    exc : BaseException
        The exception caught.

    Returns
    -------
    bool
        True when ``exc`` or one of the exceptions it was raised from is a KeyboardInterrupt.
    """
    seen: BaseException | None = exc
    for _ in range(16):  # a chain of causes is short; never loop on a cyclic one
        if seen is None:
            return False
        if isinstance(seen, KeyboardInterrupt):
            return True
        seen = seen.__cause__ or seen.__context__
    return False
