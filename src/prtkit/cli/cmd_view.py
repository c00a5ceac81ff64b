"""prtkit view: real-time PRT relighting of a bake in the web browser (docs/viewer.md).

    prtkit view BAKED.glb [--light ENVMAP|light.json] [--port P] [--no-open]
    prtkit view [--light ...]                          (no bake: the page waits for one dropped or picked)
    prtkit view PROBES.glb|npz [--scene MESH] ...     (a probe grid, the scene drawn lit by the probes)
    prtkit view LOBES.glb --self-shadow rasterize [--raster-radius R]   (each pose's own shadows, on the GPU)

Serves the built viewer (package data, see prtkit.resources) and exactly the given files on
127.0.0.1 (:mod:`prtkit.cli.viewer_server`), prints the page URL, opens a
browser unless --no-open, and runs until Ctrl-C.
"""

from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path

from ..errors import PrtkitError
from ._args import check_bake_and_light, light_source
from .render_ldprt import add_self_shadow_args
from .summary import add_quiet_arg


def register(sub) -> None:
    p = sub.add_parser(
        "view",
        help="real-time relighting of a bake in the web browser (local server)",
        description="Serve the web viewer for BAKED on http://127.0.0.1 (this machine only) and open it: "
        "orbit the camera, rotate the environment, change exposure and transfer set in real "
        "time.  Stop with Ctrl-C.  The viewer must be built first (make demo, or "
        "cd viewer && npm ci && npm run build).",
    )
    p.add_argument(
        "baked",
        metavar="BAKED",
        nargs="?",
        help="a .glb (or .npz) written by prtkit bake; none: the page opens empty and waits for a bake "
        "dropped on it or picked with its file button",
    )
    p.add_argument(
        "--light",
        type=light_source,
        metavar="ENVMAP|LIGHT.json",
        help="an environment map (.exr/.hdr/..., also drawn as the background) or a light JSON; "
        "default: the first bundled HDRI, others selectable in the page",
    )
    p.add_argument(
        "--scene",
        metavar="MESH",
        help="a probe grid only: the scene it was baked in (a mesh, or a surface bake .glb), drawn lit by the "
        "probes; default: the mesh the probe .glb carries, if any",
    )
    p.add_argument(
        "--port", default="8765", metavar="P", help="TCP port on 127.0.0.1 (default 8765; 0 picks a free one)"
    )
    p.add_argument("--no-open", action="store_true", help="do not open a web browser, just print the URL")
    add_self_shadow_args(
        p,
        "skinned LDPRT .glb: the page opens shading each frame with the bake's rotated lobes (default) or with "
        "each pose's own triangles rasterised into every vertex's hemisphere on the GPU (?selfShadow=; "
        "docs/viewer.md)",
    )
    add_quiet_arg(p, "print only the page URL (on stdout): no serving/stopped lines on stderr")
    p.set_defaults(func=run)


def _port(text: str) -> int:
    try:
        v = int(text)
    except (TypeError, ValueError):
        v = -1
    if not 0 <= v <= 65535:
        raise PrtkitError(f"--port: expected an integer in 0..65535, got {text!r}")
    return v


def _check_inputs(baked: Path, light: Path | None) -> None:
    """Fail early (one line, exit 2) on inputs the page could not use; warn on a bake it will reject."""
    from ..kinds.dynamic.animate_glb import check_dynamic_view
    from ..kinds.registry import kind_of
    from .render_ldprt import check_view as check_ldprt_view

    if not baked.is_file():
        raise PrtkitError(f"{baked}: no such file")
    suffix = baked.suffix.lower()
    if suffix not in (".glb", ".npz"):
        raise PrtkitError(
            f"{baked}: the viewer shows .glb (or .npz) bakes, not {suffix or 'this file'!r}; "
            f"write one with prtkit bake MESH -o {baked.stem}.glb"
        )
    kind = kind_of(baked)  # the registry decides; each kind's page has its own checks
    kind.require(
        "view", baked, "the viewer shows SH, wavelet, glossy wavelet, texture, LDPRT bakes, dynamic scenes, probe grids"
    )
    if kind.name in ("wavelet", "wavelet_glossy"):  # docs/viewer.md, "Wavelet bakes", "Glossy wavelet bakes"
        return _check_wavelet(baked, light)
    if kind.name == "dynamic":  # prtkit animate -o OUT.glb, shaded live (docs/viewer.md, "Dynamic scenes")
        return check_dynamic_view(baked, light)
    if kind.name == "ldprt":  # played with its skin animation (docs/viewer.md, "LDPRT bakes")
        return check_ldprt_view(baked, light)
    order = None
    try:
        bake = kind.load(baked)  # an SH bake per vertex, a texture bake per pixel
        order = bake.order
    except PrtkitError as exc:
        if suffix == ".npz":
            raise
        # Served anyway: the page shows the same problem in words (and this keeps it testable).
        print(f"prtkit: warning: {str(exc).splitlines()[0]}; the page will show this error", file=sys.stderr)
    else:
        from ..relight.finite import check_unit_light  # the page relights in float32

        check_unit_light(getattr(bake, "transfer", None), baked)
        if (c := getattr(bake, "compressed", None)) is not None and len(c.shape) != 2:
            print(
                f"prtkit: warning: {baked}: a compressed glossy bake; the viewer draws compressed diffuse bakes "
                f"only (view the uncompressed bake); the page will show this error",
                file=sys.stderr,
            )
    if light is None:
        return
    if light.suffix.lower() == ".json":
        from ..lights import load_light
        from ..sh import order_of

        L = load_light(light)
        n = order_of(L.shape[0])  # load_light checked it is order**2
        if order is not None and n != order:
            raise PrtkitError(
                f"{light}: light has order {n} but the bake has order {order}; "
                f"re-project it with 'prtkit light SOURCE --order {order}' (or pass the map itself)"
            )
    else:
        from ..lights import load_environment

        load_environment(light)


def _check_wavelet(baked: Path, light: Path | None) -> None:
    """A wavelet or glossy wavelet bake is relit in the page from an environment map (docs/viewer.md, "Wavelet
    bakes"); a compressed glossy wavelet .npz has no sparse rows for the page (its .glb cannot hold it)."""
    from ..kinds.registry import light_kind, load_any
    from ..lights import load_environment

    bake = load_any(baked)  # a .npz is served as its kind's .glb layout (viewer_server)
    if getattr(bake, "compressed", None) is not None:
        raise PrtkitError(
            f"{baked}: a compressed glossy wavelet bake; the viewer draws the sparse rows: view the bake it was "
            "compressed from (prtkit render and relight take this one)"
        )
    if light is not None and light.suffix.lower() == ".json":
        raise PrtkitError(f"{light}: an SH light cannot light a wavelet bake; pass the environment map itself")
    if light is not None and light_kind(light) == "wavelet":  # the page resamples the map itself as it turns
        raise PrtkitError(
            f"{light}: a wavelet light file cannot be turned in the viewer; pass the environment map itself "
            "(prtkit relight and render take the light file)"
        )
    if light is not None:
        load_environment(light)


def _check_light_alone(light: Path | None) -> None:
    """Without a bake: a light the page could not use fails early all the same (no order to match yet)."""
    if light is None:
        return
    if light.suffix.lower() == ".json":
        from ..lights import load_light

        load_light(light)
    else:
        from ..lights import load_environment

        load_environment(light)


def _with_scene(baked: Path, scene: str | None, scratch: Path) -> Path:
    """The probe grid as the .glb the page reads, carrying the mesh ``scene`` (docs/probes.md, "Viewer")."""
    from ..geometry import load_mesh
    from ..io.atomic import renames_at_once  # a scratch file read by the server: renamed at once
    from ..kinds.registry import kind_of, save_bake

    if scene is None:
        return baked
    kind = kind_of(baked)
    kind.require("scene", baked, "--scene applies to a probe grid only")
    out = scratch / f"{baked.stem}.glb"
    with renames_at_once():
        save_bake(out, kind.load(baked), scene=load_mesh(scene))
    return out


def run(args) -> int:
    import tempfile

    from . import viewer_server as vs

    port = _port(args.port)
    dist = vs.find_dist()
    light = Path(args.light) if args.light else None
    if args.baked is None:
        if args.scene is not None:
            raise PrtkitError("--scene: applies to a probe grid given as BAKED")
        check_bake_and_light(None, light)
        _check_light_alone(light)
        extra = _self_shadow_params(args, None)
        return _serve(args, vs.ViewerServer(None, light, port=port, dist=dist), extra)
    baked = Path(args.baked)
    check_bake_and_light(baked, light)
    _check_inputs(baked, light)
    extra = _self_shadow_params(args, baked)
    with tempfile.TemporaryDirectory(prefix="prtkit-view-") as scratch:
        server = vs.ViewerServer(_with_scene(baked, args.scene, Path(scratch)), light, port=port, dist=dist)
        return _serve(args, server, extra)


def _self_shadow_params(args, baked: Path | None) -> dict:
    """The page's ``selfShadow`` and ``rasterRadius`` URL parameters of --self-shadow and --raster-radius (LDPRT
    bakes only; docs/viewer.md, "LDPRT bakes"), or a one-line refusal."""
    from .render_ldprt import check_raster_radius, refuse_self_shadow

    if getattr(args, "self_shadow", None) is None and getattr(args, "raster_radius", None) is None:
        return {}
    if baked is None:
        refuse_self_shadow(args, "the empty page")
    from ..kinds.registry import kind_of

    if kind_of(baked).name != "ldprt":
        refuse_self_shadow(args, baked)
    rasterize = check_raster_radius(args)
    out = {"selfShadow": args.self_shadow}
    if rasterize and args.raster_radius is not None:
        out["rasterRadius"] = repr(float(args.raster_radius))
    return out


def _serve(args, server, extra: dict | None = None) -> int:
    what = Path(args.baked).name if args.baked else "the viewer (no bake: drop or pick one in the page)"
    light = Path(args.light) if args.light else None
    url = server.page_url(**(extra or {}))

    def _terminate(signum, frame):  # SIGTERM stops as cleanly as Ctrl-C: a server's normal end, exit 0
        raise KeyboardInterrupt

    old: dict = {}
    try:
        if threading.current_thread() is threading.main_thread():
            # Our own handlers while serving: stopping the server is no interruption (prtkit.cli's
            # handlers would report exit 130 / 143 for it).
            old = {sig: signal.signal(sig, _terminate) for sig in (signal.SIGINT, signal.SIGTERM)}
        print(url, flush=True)
        if not args.quiet:
            print(
                f"prtkit view: serving {what}"
                f"{f' under {light.name}' if light else ''} on {server.origin} (this machine only); "
                f"press Ctrl-C to stop",
                file=sys.stderr,
                flush=True,
            )
        if not args.no_open:
            import webbrowser

            threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.httpd.server_close()
        for sig, handler in old.items():
            signal.signal(sig, handler)
    if not args.quiet:
        print("prtkit view: stopped", file=sys.stderr, flush=True)
    return 0
