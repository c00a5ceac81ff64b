"""The one place that maps the library's parameter names to the CLI's flags (docs/architecture.md, rule 4).

Below ``cli/`` an error names the Python parameter (:class:`prtkit.errors.ParameterError`,
``"weighting: expected one of ..."``) and words its hints for the API
(``"re-project the light at order 4"``); :func:`cli_message` renders it for the
command line when :func:`prtkit.cli.main` prints it (``"--weighting: expected one of ..."``).
"""

from __future__ import annotations

import re

from ..errors import ParameterError

#: parameter -> flag, where the flag is not "--" + the parameter with "_" as "-".
FLAGS: dict[str, str] = {
    "set_name": "--set",  # relight_bake(..., set_name) / prtkit relight --set
    "eye": "--view",  # relight_glossy_bake(..., eye) / prtkit relight --view X,Y,Z
    "preset": "--material-preset",  # Dipole.preset(name), bake_mesh(..., preset) / prtkit bake --material-preset
    "texture_size": "--texture",  # bake_texture_mesh(..., size) / prtkit bake --texture SIZE
}

#: API hint -> CLI hint, for the hints a CLI user is better served by as a command or a flag.
#: Applied to every printed message (a library error's own words stay API words).
HINTS: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"re-project the light at order (\d+)"), r"re-project it with 'prtkit light SOURCE --order \1'"),
    (
        re.compile(r"re-project the light at cube size (\d+) \(basis wavelet\)"),
        r"re-project it with 'prtkit light MAP --basis wavelet --cube-size \1'",
    ),
    (re.compile(r"\buse atlas='auto'"), "use --atlas auto"),
    (re.compile(r"\buse device='cpu'"), "use --device cpu"),
    (re.compile(r"\bbake again without resuming\b"), "bake without --resume"),
    (
        re.compile(r"\braise threshold or min_edge, or lower max_subdiv\b"),
        "raise --threshold or --min-edge, or lower --max-subdiv",
    ),
)


def flag_of(parameter: str) -> str:
    """The CLI flag of a library parameter: ``"set_name"`` -> ``"--set"``, ``"cube_size"`` -> ``"--cube-size"``."""
    return FLAGS.get(parameter, "--" + parameter.replace("_", "-"))


def cli_hints(text: str) -> str:
    """``text`` with its API hints (:data:`HINTS`) in CLI words."""
    for pattern, repl in HINTS:
        text = pattern.sub(repl, text)
    return text


def cli_message(exc: BaseException) -> str:
    """An error's message for the command line: a ParameterError as ``"--flag: problem"``, hints in CLI words."""
    text = f"{flag_of(exc.parameter)}: {exc.problem}" if isinstance(exc, ParameterError) else str(exc)
    return cli_hints(text)
