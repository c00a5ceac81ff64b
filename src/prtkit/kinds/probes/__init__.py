"""Volume PRT probes (docs/probes.md): a grid of incident-radiance transfer matrices, relit per light and
interpolated to shade anything that moves through the baked scene."""

from .bake import AUTO_PROBES, bake_probes, grid_of
from .export import ENGINE_FORMAT, engine_layout, load_probe_engine, save_probe_engine
from .files import PROBES_FORMAT, is_probes_file, load_probes, save_probes_npz
from .model import ProbeBake, grid_points, probes_summary, validate_probes
from .objects import DEFAULT_ALBEDO, object_radiance, path_points, place_object
from .relight import PROBE_LIGHT_FORMAT, probe_light, relight_probes, save_probe_light
from .shade import LEAKS, cell_weights, interpolate, probe_irradiance, probe_weights

__all__ = [
    "AUTO_PROBES",
    "bake_probes",
    "grid_of",
    "ENGINE_FORMAT",
    "engine_layout",
    "load_probe_engine",
    "save_probe_engine",
    "PROBES_FORMAT",
    "is_probes_file",
    "load_probes",
    "save_probes_npz",
    "ProbeBake",
    "grid_points",
    "probes_summary",
    "validate_probes",
    "DEFAULT_ALBEDO",
    "object_radiance",
    "path_points",
    "place_object",
    "PROBE_LIGHT_FORMAT",
    "probe_light",
    "relight_probes",
    "save_probe_light",
    "LEAKS",
    "cell_weights",
    "interpolate",
    "probe_irradiance",
    "probe_weights",
]
