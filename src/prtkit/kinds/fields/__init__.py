"""The shadow-field cache as a kind of the registry: ``SCENE.fields.npz``, which ``prtkit animate --shadows fields``
writes beside a scene (docs/dynamic.md, "Shadow fields").  It is no bake: ``prtkit info`` describes it
(fields, grids, bytes, look-up error) and every other command refuses it in one line naming it.
"""

from __future__ import annotations

from .kind import KIND, describe, load, sniff

__all__ = ["KIND", "describe", "load", "sniff"]
