"""GLSL shared by the offscreen renderer and the web viewer (docs/rendering.md).

The files carry no ``#version`` line: each host prepends its own (desktop
``#version 330 core`` or WebGL2 ``#version 300 es`` plus precision
statements) and its ``#define``s, then resolves ``#include "file.glsl"``
lines, looked up here and then in :mod:`prtkit.runtimes.engine`.  The shading
arithmetic (SH, T.L, CPCA, glossy, LDPRT) is not repeated here: the shaders
include the engine runtime's ``prtkit.glsl``, whose shared functions compile
as GLSL 3.30 and ES 3.00, and ``prt_fetch.glsl`` reads this renderer's
textures and light uniform into the arrays they take (docs/runtime.md).
:func:`prtkit.runtimes.gl.shaders.shader_source` does both for Python.
"""
