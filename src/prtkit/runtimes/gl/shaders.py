"""GLSL sources from ``prtkit/runtimes/glsl``: ``#include`` resolution and ``#version``/``#define`` headers.

The shader files carry no ``#version`` line; each host prepends its own (desktop
``#version 330 core`` or WebGL2 ``#version 300 es`` plus precision statements).
The web viewer does the same in TypeScript (viewer/src/core/shaders.ts).

An ``#include`` names a file of ``prtkit/runtimes/glsl`` or, failing that, of the
engine runtime, ``prtkit/runtimes/engine``: the SH, T.L, CPCA, glossy and LDPRT
arithmetic lives once, in its ``prtkit.glsl`` (docs/runtime.md), whose shared
functions compile as GLSL 3.30 and ES 3.00 (its storage-buffer layer needs 4.30).
"""

from __future__ import annotations

import re
from importlib import resources

from ...errors import PrtkitError

_TARGETS = {
    "gl330": "#version 330 core\n",
    # WebGL2 / GLSL ES 3.00; a desktop GL 4.3+ context (ARB_ES3_compatibility) compiles it too.
    "es300": "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n",
}
_INCLUDE = re.compile(r'^[ \t]*#include[ \t]+"([^"]+)"[ \t]*$', re.M)


# --------------------------------------------------------------------------- shaders


# Where an #include is looked up, in order: the renderer's own files, then the engine runtime's GLSL.
_SHADER_PACKAGES = ("prtkit.runtimes.glsl", "prtkit.runtimes.engine")


def _shader_file(name: str) -> str:
    for package in _SHADER_PACKAGES:
        f = resources.files(package).joinpath(name)
        if f.is_file():
            return f.read_text(encoding="utf-8")
    raise PrtkitError(f"shader {name!r} is missing from prtkit/runtimes/glsl and prtkit/runtimes/engine")


def resolve_includes(name: str) -> str:
    """Text of shader file ``name`` with each ``#include "f.glsl"`` line replaced by that file, recursively.

    Each file is included at most once per program (later includes of it,
    direct or nested, become a comment), the way ``#pragma once`` works, so
    include cycles end too.

    Examples
    --------
    Every ``#include`` is replaced, each file at most once.

    >>> from prtkit.runtimes.gl.shaders import resolve_includes
    >>> src = resolve_includes("prt.frag")
    >>> '#include "' in src, src.count("// begin tonemap.glsl")
    (False, 1)
    """
    done: set[str] = set()

    def expand(fname: str) -> str:
        done.add(fname)

        def sub(m):
            inc = m.group(1)
            if inc in done:
                return f"// (already included: {inc})"
            return f"// begin {inc}\n{expand(inc)}\n// end {inc}"

        return _INCLUDE.sub(sub, _shader_file(fname))

    return expand(name)


def shader_source(name: str, target: str = "gl330", defines: dict | None = None) -> str:
    """Complete GLSL for shader file ``name``: ``#version`` for ``target``, ``#define``s, includes resolved.

    ``target`` is "gl330" (desktop core profile) or "es300" (WebGL2 / GLSL
    ES 3.00).  ``defines`` maps macro names to values, e.g. for
    prt_diffuse.vert ``{"PRT_CHANNELS": 3, "PRT_QUADS": 4}``.

    Examples
    --------
    >>> from prtkit.runtimes.gl.shaders import shader_source
    >>> src = shader_source("prt_diffuse.vert", "es300", {"PRT_CHANNELS": 3, "PRT_QUADS": 4})
    >>> src.splitlines()[0], "#define PRT_QUADS 4" in src, '#include "' in src
    ('#version 300 es', True, False)
    >>> shader_source("prt.frag", "gl450")
    Traceback (most recent call last):
    ...
    ValueError: target: expected one of gl330, es300, got 'gl450'
    """
    if target not in _TARGETS:
        raise ValueError(f"target: expected one of {', '.join(_TARGETS)}, got {target!r}")
    head = _TARGETS[target] + "".join(f"#define {k} {v}\n" for k, v in (defines or {}).items())
    # #line keeps compiler messages pointing at the file's own line numbers (roughly, past includes).
    return head + "#line 1\n" + resolve_includes(name)
