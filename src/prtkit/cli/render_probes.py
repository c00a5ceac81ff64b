"""``prtkit render SCENE_BAKE --probes PROBES.npz --object MESH [--path ...] --light L -o OUT``: a dynamic object
moving through a baked scene, lit per vertex by the probe grid, the scene by its own bake (docs/probes.md, "Render").

The scene is drawn by its kind's GPU mesh under the SH light (``runtimes.gl.upload_any_bake``); the object, placed
at the points of ``--path`` (:func:`prtkit.kinds.probes.place_object`), gets the exit radiance
albedo E / pi of :func:`prtkit.kinds.probes.object_radiance` at its world-space vertices and normals, drawn
with the vertex-colour mesh (``runtimes.gl.ColorMesh``) in the same frame and depth buffer.  A still shows it at
the first point (``--trail``: at every point), ``--animate`` moves it along the path over ``--frames`` frames.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

from ..errors import PrtkitError
from ._args import floats, light_files, mesh_source, real, view_settings
from .summary import note

#: ``--object sphere``: a unit icosphere built here (exact normals), no file needed.
SPHERE = "sphere"
FRAMINGS = ("scene", "object")


def _object_source(text: str) -> str:
    return text if text == SPHERE else mesh_source(text)


def add_args(p) -> None:
    """The flags of a probe-lit object in ``prtkit render`` (registered by ``cmd_render``)."""
    g = p.add_argument_group("a dynamic object lit by a probe grid (docs/probes.md)")
    g.add_argument("--probes", metavar="PROBES.npz", help="probe grid of the scene (prtkit bake SCENE --probes)")
    g.add_argument(
        "--object",
        type=_object_source,
        metavar="MESH",
        help="the object to move through the scene: a mesh file, a bundled mesh (bunny) or 'sphere'",
    )
    g.add_argument(
        "--path",
        metavar="X,Y,Z;X,Y,Z;...",
        help="points the object's centre visits (default: the probe grid's centre); a still shows the first",
    )
    g.add_argument(
        "--object-radius",
        type=real("--object-radius", above=0.0),
        metavar="R",
        help="the object's bounding radius in scene units (default: a tenth of the scene's)",
    )
    g.add_argument(
        "--albedo",
        type=floats((1, 3), "--albedo", 0.0, 1.0),
        metavar="R,G,B",
        help="the object's linear diffuse albedo (default: its vertex colours, else 0.8)",
    )
    g.add_argument("--trail", action="store_true", help="a still with the object at every point of --path")
    g.add_argument("--framing", metavar="scene|object", help="what the camera frames (default scene)")


def wanted(args) -> bool:
    """Whether ``prtkit render`` was asked for a probe-lit object (any of this module's flags)."""
    return any(
        v not in (None, False)
        for v in (args.probes, args.object, args.path, args.object_radius, args.albedo, args.trail, args.framing)
    )


def _path(text: str | None, default) -> np.ndarray:
    import numpy as np

    if text is None:
        return np.asarray(default, np.float64)[None]
    pts = []
    for part in text.replace(" ", "").strip(";").split(";"):
        try:
            v = [float(x) for x in part.split(",")]
        except ValueError:
            v = []
        if len(v) != 3 or not np.all(np.isfinite(v)):
            raise PrtkitError(f"--path: expected X,Y,Z points separated by ';', got {part!r}")
        pts.append(v)
    return np.asarray(pts, np.float64)


def _object_mesh(spec: str):
    import numpy as np

    from ..geometry import finish_mesh, load_mesh

    if spec == SPHERE:
        import trimesh

        s = trimesh.creation.icosphere(subdivisions=4)
        v = np.asarray(s.vertices, np.float64)
        return finish_mesh(SPHERE, v, np.asarray(s.faces), normals=v / np.linalg.norm(v, axis=1, keepdims=True))
    return load_mesh(spec)


class _Together:
    """The scene's mesh and the object's vertex-colour mesh drawn into one frame (one depth buffer)."""

    def __init__(self, parts):
        self.parts = parts  # [(GpuMesh, what its draw takes as "light")]

    def draw(self, _light, camera, exposure_scale: float, linear: bool) -> None:
        for mesh, light in self.parts:
            mesh.draw(light, camera, exposure_scale, linear)


def run(args) -> int:
    import numpy as np

    from ..io.animation import check_animation_writer, write_animation
    from ..io.atomic import check_output
    from ..io.images import write_image
    from ..kinds.probes import load_probes, object_radiance, path_points, place_object, probe_light, relight_probes
    from ..kinds.registry import kind_of
    from ..kinds.sh.relight import resolve_light
    from ..lights import load_environment
    from ..relight.finite import check_finite_radiance
    from ..runtimes import gl as render
    from ._args import integer
    from .render_common import IMAGE_SUFFIXES, background_of

    if args.probes is None or args.object is None or not args.baked:
        raise PrtkitError(
            "a probe-lit object needs SCENE_BAKE, --probes PROBES.npz and --object MESH "
            "(prtkit render SCENE_BAKE --probes PROBES.npz --object MESH --light L -o OUT)"
        )
    for flag, val in (("--compare", args.compare), ("--turntable", args.turntable), ("--time", args.time)):
        if val is not None:
            raise PrtkitError(f"{flag} does not apply to a probe-lit object (--probes)")
    if args.animate and args.trail:
        raise PrtkitError("--trail draws every point of --path in a still; --animate moves the object along it")
    framing = args.framing or "scene"
    if framing not in FRAMINGS:
        raise PrtkitError(f"--framing: expected scene or object, got {framing!r}")
    scene_path, light_path = Path(args.baked), Path(args.light)
    out = Path(args.output)
    check_output(out, [scene_path, args.probes, *light_files(args.light)])
    if args.animate:
        check_animation_writer(out)
    elif out.suffix.lower() not in IMAGE_SUFFIXES:
        raise PrtkitError(
            f"{out}: unknown image format {out.suffix!r} (use {', '.join(IMAGE_SUFFIXES)}; GIF: --animate)"
        )
    n_frames = (48 if args.frames is None else integer(args.frames, "--frames", 1, 3600)) if args.animate else 1
    width, height, yaw, pitch, dist, fov, exposure, fps, samples, rotate, rot = view_settings(args)

    kind = kind_of(scene_path)
    kind.require("render", scene_path, "--probes draws the scene of a renderable bake")
    scene = kind.load(scene_path)
    if getattr(scene, "order", None) is None:  # its GPU mesh takes radiance from the CPU, not an SH light
        kind.refuse(scene_path, "--probes draws SH, texture and LDPRT scene bakes under an SH light")
    probes = load_probes(args.probes)
    mesh = _object_mesh(args.object)
    scene_light = resolve_light(light_path, scene.order, rotate)
    incident = relight_probes(probes, probe_light(light_path, probes.order, rotate))
    albedo = args.albedo if args.albedo is not None else mesh.albedo
    if albedo is not None and len(np.shape(albedo)) == 1 and len(albedo) == 1:
        albedo = list(albedo) * 3

    scene_pos = np.asarray(scene.positions, np.float64)
    centre, scene_r = render.bounding_sphere(scene_pos)
    radius = args.object_radius if args.object_radius is not None else scene_r / 10.0
    path = _path(args.path, np.asarray(probes.bounds, np.float64).mean(0))
    points = path if args.trail else path_points(path, n_frames)
    placed = [place_object(mesh.positions, at, radius) for at in points]
    radiance = [object_radiance(probes, incident, p, mesh.normals, albedo) for p in placed]
    if not all(np.all(np.isfinite(b)) for b in radiance):
        raise PrtkitError(f"{light_path}: the light gives NaN or Inf radiance on the object")
    if args.trail:  # one mesh: every copy at once
        f = len(mesh.positions)
        shots = [(np.vstack(placed), np.vstack([mesh.faces + i * f for i in range(len(placed))]), np.vstack(radiance))]
    else:
        shots = [(p, mesh.faces, b) for p, b in zip(placed, radiance)]
    framed = np.vstack([s[0] for s in shots] + ([scene_pos] if framing == "scene" else []))
    cam = render.orbit_camera(framed, width, height, yaw, pitch, dist, fov)
    background = background_of(args.background, light_path.suffix.lower() != ".json")
    if background == "env":
        background = load_environment(light_path)
    linear = out.suffix.lower() in (".exr", ".hdr") and not args.animate
    frames = []
    from .. import progress

    bar = progress.progress(len(shots), "frames", unit="frame", quiet=args.quiet or not args.animate)
    with bar, render.OffscreenRenderer(width, height, samples=samples) as r:
        scene_mesh = render.upload_any_bake(r, scene, getattr(scene, "transfer_set", lambda s: None)(args.set_name))

        def frame(shot, linear):
            obj = render.ColorMesh(r, shot[0], shot[1])
            try:
                both = _Together([(scene_mesh, scene_light), (obj, shot[2])])
                return r.render(both, None, cam, exposure=exposure, background=background, env_rotation=rot,
                                linear=linear)  # fmt: skip
            finally:
                obj.release()

        if not linear:  # tone mapping hides inf (white) and NaN: look at the first frame's radiance itself
            check_finite_radiance(frame(shots[0], True), scene_path, light_path)
        for shot in shots:
            frames.append(frame(shot, linear))
            bar.update(1)
    if args.animate:
        write_animation(out, np.stack(frames), fps)
    else:
        write_image(out, frames[0] if linear else frames[0].astype(np.float32) / 255.0, encoded=not linear)
    note(args, outputs=[str(out)], width=width, height=height, frames=len(frames), bakes=1, light=light_path.name)
    if not args.quiet:
        what = f"{len(frames)} frames" if args.animate else f"{width}x{height}"
        print(
            f"wrote {out} ({what}, {Path(args.object).name} at {len(points)} point(s) lit by {probes.n_probes} "
            f"probes, light {light_path.name})",
            file=sys.stderr,
        )
    return 0
