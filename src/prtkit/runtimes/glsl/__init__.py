"""GLSL shared by the offscreen renderer and the web viewer (docs/rendering.md).

The files carry no ``#version`` line: each host prepends its own (desktop
``#version 330 core`` or WebGL2 ``#version 300 es`` plus precision
statements) and its ``#define``s, then resolves ``#include "file.glsl"``
lines.  :func:`prtkit.runtimes.gl.gl.shader_source` does both for Python.
"""
