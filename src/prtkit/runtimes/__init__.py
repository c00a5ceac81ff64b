"""The real-time half of the bakes, where engines meet them: one drawer per target.

* :mod:`.glsl` -- the GLSL files, shared by :mod:`.gl`, the web viewer (``viewer/``) and engine users.
* :mod:`.gl` -- offscreen OpenGL through EGL: cameras, texel packing, the renderer, one GPU mesh per kind.
* :mod:`.engines` -- SH lights in engines' own bases and files (three.js, Filament, Unity).
"""
