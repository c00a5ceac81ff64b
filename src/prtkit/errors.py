"""Errors that the CLI reports as one line (no traceback) with a non-zero exit."""

from __future__ import annotations


class PrtkitError(Exception):
    """A user-facing error: bad input file, wrong option, mismatched data.

    The message should name the file or option and the problem, e.g.
    ``"light.json: order 3 does not match the bake's order 4"``.

    Examples
    --------
    >>> from prtkit.errors import InputError, OutputError, ParameterError, PrtkitError
    >>> all(issubclass(e, PrtkitError) for e in (InputError, OutputError, ParameterError))
    True
    """


class InputError(PrtkitError):
    """A file could not be read or holds invalid data.

    Examples
    --------
    >>> from prtkit.errors import InputError
    >>> e = InputError("light.json", "order 3 does not match the bake's order 4")
    >>> str(e), e.path, e.problem
    ("light.json: order 3 does not match the bake's order 4", 'light.json', "order 3 does not match the bake's order 4")
    """

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class ParameterError(PrtkitError, ValueError):
    """A bad value of one parameter of a library function: ``"weighting: expected one of ..."``.

    ``parameter`` is the Python API's name (``weighting``, ``set_name``), never
    a CLI flag; the CLI maps it to its flag when it prints the error
    (``prtkit.cli._params``).  ``problem`` says what is wrong, and any hint in
    API words (``"re-project the light at order 4"``).  Also a ValueError, so
    that callers of functions documented to raise ValueError keep working.

    Examples
    --------
    Also a ValueError, and it survives pickling (an error raised in a worker process).

    >>> import pickle
    >>> from prtkit.errors import ParameterError
    >>> e = pickle.loads(pickle.dumps(ParameterError("weighting", "expected one of area, none")))
    >>> str(e), e.parameter, isinstance(e, ValueError)
    ('weighting: expected one of area, none', 'weighting', True)
    """

    def __init__(self, parameter: str, problem: str):
        self.parameter = parameter
        self.problem = problem
        super().__init__(f"{parameter}: {problem}")

    def __reduce__(self):  # pickled as its two arguments (an error raised in a worker process)
        return type(self), (self.parameter, self.problem)


class MissingExtra(PrtkitError):
    """An optional dependency that a feature needs is not installed; the message names the pip extra.

    ``"texture bakes need the package xatlas, which is not installed: pip install 'prtkit[texture]'"``

    Examples
    --------
    >>> from prtkit.errors import MissingExtra
    >>> str(MissingExtra("texture bakes", "xatlas", "texture"))
    "texture bakes need the package xatlas, which is not installed: pip install 'prtkit[texture]'"
    """

    def __init__(self, feature: str, package: str, extra: str):
        self.feature, self.package, self.extra = feature, package, extra
        super().__init__(f"{feature} need the package {package}, which is not installed: pip install 'prtkit[{extra}]'")


def require_extra(module: str, feature: str, extra: str, package: str | None = None):
    """``importlib.import_module(module)``, or :class:`MissingExtra` naming ``feature`` and the extra to install.

    Examples
    --------
    >>> from prtkit.errors import require_extra
    >>> require_extra("json", "light files", "core").__name__
    'json'
    >>> require_extra("no_such_module_xyz", "magic bakes", "magic", package="xyz")
    Traceback (most recent call last):
    ...
    prtkit.errors.MissingExtra: magic bakes need the package xyz, which is not installed: pip install 'prtkit[magic]'
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(feature, package or module, extra) from None


class OutputError(PrtkitError):
    """A file could not be written (full disk, refused target, ...); ``errno`` as the OS gave it, if any.

    The message names the file the user asked for, never the hidden
    temporary file of an atomic write: ``"x.exr: no space left on device"``.

    Examples
    --------
    >>> import errno
    >>> from prtkit.errors import OutputError
    >>> e = OutputError("x.exr", "no space left on device", errno.ENOSPC)
    >>> str(e), e.errno == errno.ENOSPC
    ('x.exr: no space left on device', True)
    """

    def __init__(self, path, problem: str, errno: int | None = None):
        self.path = str(path)
        self.problem = problem
        self.errno = errno
        super().__init__(f"{self.path}: {problem}")


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread by the CLI's SIGINT handler (Ctrl-C).

    A subclass rather than KeyboardInterrupt itself: CPython remembers a bare
    KeyboardInterrupt that crossed C code running Python source (an
    extension's import) and, even when prtkit handled it and exits 130,
    kills itself with SIGINT at exit (status -2); it checks the exact type.

    Examples
    --------
    Cleanups that handle Ctrl-C handle it too; the exact type tells it apart.

    >>> from prtkit.errors import Interrupted, Terminated
    >>> issubclass(Interrupted, KeyboardInterrupt), type(Interrupted()) is KeyboardInterrupt
    (True, False)
    >>> issubclass(Terminated, Interrupted)  # SIGTERM is not Ctrl-C
    False
    """


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by the CLI's SIGTERM handler.

    A subclass of KeyboardInterrupt, so every cleanup that handles Ctrl-C
    (atomic writes removing their temporary file, worker pools stopping)
    handles SIGTERM the same way; the CLI tells them apart by the exit
    status (130 for SIGINT, 143 for SIGTERM).

    Examples
    --------
    >>> from prtkit.errors import Terminated
    >>> try:
    ...     raise Terminated
    ... except KeyboardInterrupt as exc:
    ...     print(type(exc).__name__)
    Terminated
    """
