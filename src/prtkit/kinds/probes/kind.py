"""The probe-grid kind in the registry: incident-radiance transfer at points of a volume (docs/probes.md)."""

from __future__ import annotations

from ..base import BakeKind
from .files import is_probes_file, load_probes, save_probes
from .model import ProbeBake, probes_summary
from .relight import relight


def describe(path, bake: ProbeBake) -> dict:
    return {"file": str(path), **probes_summary(bake)}


KIND = BakeKind(
    name="probes",
    label="probe grid",
    model=ProbeBake,
    sniff=is_probes_file,
    load=load_probes,
    save=save_probes,
    describe=describe,
    relight=relight,
    capabilities=frozenset({"relight", "view", "scene", "stream", "resume", "distributed"}),
    doc="docs/probes.md",
)
