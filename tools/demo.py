"""`make demo`: run the main job on bundled data and say where the outputs are.

Each step runs the public CLI or example script exactly as a user would.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from prtkit.resources import data_dir, hdri_dir

ROOT = Path(__file__).resolve().parent.parent


def _shown(p: Path) -> Path:
    """A path as the user would type it from the checkout (absolute when outside it, e.g. OUT=/tmp/x)."""
    p = Path(p).resolve()
    return p.relative_to(ROOT) if p.is_relative_to(ROOT) else p


def run(cmd: list[str]) -> None:
    print("$ " + " ".join(str(c) for c in cmd), flush=True)
    t = time.perf_counter()
    subprocess.run([str(c) for c in cmd], check=True, cwd=ROOT)
    print(f"  ({time.perf_counter() - t:.1f} s)", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out", type=Path)
    args = ap.parse_args()
    out = (ROOT / args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    py = sys.executable
    prt = [py, "-m", "prtkit"]
    written: list[tuple[str, Path]] = []

    # 1. The seed's chapter 2: basis fitting figures.
    run([py, "examples/seed_fitting.py", "--out", out / "fitting"])
    written.append(("basis-fitting figures (seed chapter 2)", out / "fitting"))
    run([py, "examples/seed_pca.py", "--out", out / "pca"])
    written.append(("the seed's PCA demonstration (chapter 4)", out / "pca" / "seed_pca.png"))

    hdri = sorted(hdri_dir().glob("*.exr"))
    if hdri:
        # 2. Light: project a bundled HDRI to SH, with a preview picture.
        run(prt + ["light", hdri[0], "-o", out / "light.json", "--order", "5", "--preview", out / "light_preview.png"])
        written.append(("SH light (order 5) and its preview", out / "light.json"))

    # 3. Bake the bundled Stanford bunny (shadowed and interreflected) and relight it under the HDRI.
    bunny = ROOT / "assets" / "meshes" / "bunny.ply"
    run(prt + ["bake", bunny, "-o", out / "bunny_shadowed.npz", "--mode", "shadowed", "--order", "4", "--rays", "256"])
    run(
        prt
        + [
            "bake",
            bunny,
            "-o",
            out / "bunny_interreflected.glb",
            "--mode",
            "interreflected",
            "--order",
            "4",
            "--rays",
            "256",
            "--bounces",
            "2",
            "--channels",
            "3",
            "--albedo",
            "0.85,0.7,0.55",
            "--store-all",
        ]
    )
    written.append(("bunny bakes (.npz and .glb with all transfer sets)", out / "bunny_interreflected.glb"))
    if hdri:
        run(prt + ["relight", out / "bunny_interreflected.glb", "--light", hdri[0], "-o", out / "bunny_relit.ply"])
        run(prt + ["relight", out / "bunny_shadowed.npz", "--light", hdri[0], "-o", out / "bunny_shadowed_relit.npz"])
        written.append(("relit vertex colours (PLY, opens in any mesh viewer)", out / "bunny_relit.ply"))

        # 4. Pictures: the three transfer sets side by side, and a turntable.
        env = hdri_dir() / "venice_sunset_512.exr"
        run(
            prt
            + [
                "render",
                "--compare",
                f"{out / 'bunny_interreflected.glb'}:unshadowed",
                f"{out / 'bunny_interreflected.glb'}:shadowed",
                f"{out / 'bunny_interreflected.glb'}:interreflected",
                "--light",
                env,
                "--size",
                "384x384",
                "--exposure=-1",
                "-o",
                out / "bunny_compare.png",
                "-q",
            ]
        )
        written.append(("unshadowed | shadowed | interreflected under one HDRI", out / "bunny_compare.png"))
        run(
            prt
            + [
                "render",
                out / "bunny_interreflected.glb",
                "--light",
                env,
                "--exposure=-1",
                "--size",
                "320x320",
                "--turntable",
                "24",
                "-o",
                out / "bunny_turntable.gif",
                "-q",
            ]
        )
        written.append(("turntable of the interreflected bunny", out / "bunny_turntable.gif"))

        # 5. Compression: clustered PCA, relit straight from the compressed form.
        run(
            prt
            + [
                "compress",
                out / "bunny_interreflected.glb",
                "-o",
                out / "bunny_cpca.npz",
                "--clusters",
                "32",
                "--pca",
                "6",
                "--bits",
                "16",
            ]
        )
        written.append(("CPCA-compressed bake (32 clusters x 6 vectors, 16-bit)", out / "bunny_cpca.npz"))

    # 6. Translucency: a marble bunny next to the diffuse one, lit from behind.
    run(
        prt
        + [
            "bake",
            bunny,
            "-o",
            out / "bunny_marble.npz",
            "--mode",
            "subsurface",
            "--material-preset",
            "marble",
            "--length-scale",
            "100",
            "--order",
            "4",
            "--rays",
            "256",
            "--bounces",
            "0",
        ]
    )
    run(
        prt
        + [
            "light",
            "--sun",
            "0.3,0.5,-1",
            "--intensity",
            "3",
            "--sky",
            "0.05,0.05,0.06:0.02,0.02,0.02",
            "--order",
            "4",
            "-o",
            out / "back_light.json",
        ]
    )
    run(
        prt
        + [
            "render",
            "--compare",
            out / "bunny_shadowed.npz",
            out / "bunny_marble.npz",
            "--light",
            out / "back_light.json",
            "--background",
            "0.05,0.05,0.06",
            "--size",
            "384x384",
            "-o",
            out / "bunny_translucent.png",
            "-q",
        ]
    )
    written.append(("diffuse | marble (subsurface) bunny under a back light", out / "bunny_translucent.png"))

    # 7. Glossy PRT: transfer matrices, view-dependent shading, turntable.
    run(
        prt
        + [
            "bake",
            bunny,
            "-o",
            out / "bunny_glossy.npz",
            "--material",
            "glossy",
            "--lobe",
            "phong:16",
            "--specular",
            "0.5",
            "--diffuse",
            "0.4",
            "--order",
            "5",
            "--rays",
            "64",
            "--quiet",
        ]
    )
    run(
        prt
        + [
            "render",
            out / "bunny_glossy.npz",
            "--light",
            hdri_dir() / "venice_sunset_512.exr",
            "--exposure=-1",
            "--size",
            "320x320",
            "--turntable",
            "24",
            "-o",
            out / "bunny_glossy_turntable.gif",
            "-q",
        ]
    )
    written.append(("glossy bunny (order-5 transfer matrices), turntable", out / "bunny_glossy_turntable.gif"))

    # 8. All-frequency shadows: Haar wavelets against SH (error vs terms, shadow side by side).
    run([py, "examples/wavelet_vs_sh.py", "--out", out / "wavelet"])
    written.append(("wavelets vs SH: error against terms (Ng 2003 style)", out / "wavelet" / "wavelet_vs_sh.png"))
    written.append(
        ("shadow under a sun: reference | SH order 10 | wavelets 200", out / "wavelet" / "wavelet_vs_sh_shadow.png")
    )

    # 9. Deformable PRT (Sloan 2005): a bumpy tube baked with local transfer, fitted with 3 zonal lobes, bent.
    tube = out / "ldprt"
    tube.mkdir(exist_ok=True)
    run([py, "tools/ldprt_demo.py", tube / "tube.glb"])
    run(prt + ["bake", tube / "tube.glb", "-o", tube / "tube.npz", "--order", "4", "--max-distance", "0.3", "--quiet"])
    run(prt + ["ldprt", tube / "tube.npz", "-o", tube / "tube_ldprt.glb", "--lobes", "3", "--skin", tube / "tube.glb"])
    env_map = hdri_dir() / "venice_sunset_512.exr"
    run(
        prt
        + ["render", tube / "tube_ldprt.glb", "--light", env_map, "--animate", "--frames", "24", "--size", "256x256"]
        + ["--exposure=-1", "-o", tube / "tube_ldprt.gif", "-q"]
    )
    written.append(("LDPRT: a bending bumpy tube, lobes rotated in the vertex shader", tube / "tube_ldprt.gif"))

    # 10. Dynamic scene (Ren 2006, Annen 2004): balls and the bunny over a floor, soft shadows between
    # them by SH exponentiation of sphere sets, a circling point light by SH gradients.
    dyn = out / "dynamic"
    dyn.mkdir(exist_ok=True)
    run([py, "tools/make_demo_scene.py", "-o", dyn / "dynamic_scene.glb"])
    run(
        prt
        + ["animate", dyn / "dynamic_scene.glb", "--light", hdri_dir() / "venice_sunset_512.exr", "--order", "4"]
        + ["--spheres", "6", "--rays", "64", "--fps", "12", "-o", dyn / "dynamic_scene.gif"]
    )
    written.append(("dynamic scene: moving occluders and a moving point light", dyn / "dynamic_scene.gif"))
    # The same scene for the viewer (the bakes come from the cache beside the scene).
    run(
        prt
        + ["animate", dyn / "dynamic_scene.glb", "--light", env_map, "--order", "4", "--spheres", "6"]
        + ["--rays", "64", "-o", dyn / "dynamic_scene_view.glb"]
    )

    # 11. Texture-space PRT: a 36-triangle level piece baked into a 256x256 lightmap over an xatlas atlas.
    room = out / "texture"
    room.mkdir(exist_ok=True)
    run([py, "tools/room_demo.py", room / "room.obj"])
    run(
        prt
        + ["bake", room / "room.obj", "--texture", "256", "--mode", "interreflected", "--order", "4"]
        + ["--rays", "256", "-o", room / "room_prt.glb", "--quiet"]
    )
    run(prt + ["relight", room / "room_prt.glb", "--light", env_map, "-o", room / "room_lightmap.png"])
    run(prt + ["render", room / "room_prt.glb", "--light", env_map, "--size", "480x320", "-o", room / "room.png", "-q"])
    written.append(("texture-space bake: lightmap over an automatic atlas", room / "room_lightmap.png"))
    written.append(("the 36-triangle room shaded per pixel from its transfer textures", room / "room.png"))

    # 12. The tutorial's pictures: every command of docs/tutorial.md, run in out/tutorial/.
    run([py, "tools/tutorial_pictures.py", "--out", out / "tutorial"])
    written.append(("the pictures of docs/tutorial.md", out / "tutorial"))

    # 13. Volume PRT probes (docs/probes.md): a probe grid baked in step 11's room, and a ball rolling through it
    # (round the crate, along the wall) lit by the probes, the room by its lightmap, under the same light.
    probes = out / "probes"
    probes.mkdir(exist_ok=True)
    run(
        prt
        + ["bake", room / "room.obj", "--probes", "auto", "--spacing", "0.5", "--order", "4", "--rays", "512"]
        + ["-o", probes / "room_probes.npz", "--quiet"]
    )
    ball_path = "-1.5,0.15,1.3;-1.2,0.15,0.2;-0.8,0.15,-0.9;-0.3,0.15,-1.6;0.6,0.15,-1.6;1.4,0.15,-1.0;1.5,0.15,0.2"
    ball = ["render", room / "room_prt.glb", "--probes", probes / "room_probes.npz", "--object", "sphere"]
    ball += ["--object-radius", "0.15", f"--path={ball_path}", "--light", env_map, "--exposure=-1.3", "-q"]
    run(prt + ball + ["--trail", "--camera=-30,30,2.6", "--size", "640x400", "-o", out / "probes_ball.png"])
    run(prt + ball + ["--animate", "--frames", "24", "--size", "320x200", "-o", probes / "probes_ball.gif"])
    written.append(("a ball moving through the room, lit by a PRT probe grid", out / "probes_ball.png"))
    written.append(("the same, animated along its path", probes / "probes_ball.gif"))

    # 14. Shadow fields (Zhou et al. 2005, docs/dynamic.md): a box rolling past the bunny, its shadow looked up
    # in the box's precomputed occlusion field (cached beside the scene in fields_box_scene.fields.npz).
    run([py, "tools/make_demo_scene.py", "--box", "-o", dyn / "fields_box_scene.glb"])
    run(
        prt
        + ["animate", dyn / "fields_box_scene.glb", "--light", env_map, "--order", "4", "--shadows", "fields"]
        + ["--rays", "64", "--fps", "12", "-o", out / "fields_box.gif"]
    )
    run(prt + ["info", dyn / "fields_box_scene.fields.npz"])
    written.append(("a box rolling past the bunny, shadowed by its shadow field", out / "fields_box.gif"))

    # 15. Glossy all-frequency PRT (issue 27): SH glossy, separable-BRDF wavelets and triple products, errors
    # near a sun's highlight against a direct sum, Phong 50 and 200, and the highlight side by side.
    gw = out / "glossy_wavelet"
    run([py, "examples/glossy_wavelet_vs_sh.py", "--out", gw])
    written.append(("glossy SH vs separable wavelets vs triple products: errors", gw / "glossy_wavelet_vs_sh.md"))
    written.append(("the highlight: reference | best SH | best wavelet", gw / "glossy_wavelet_vs_sh_highlight.png"))

    print("\nprtkit demo finished. Outputs:")
    for what, p in written:
        print(f"  {what}: {p}")
    if (data_dir("viewer") / "index.html").exists():
        print(
            "\nOpen the real-time viewer on the demo bake with:\n"
            f"  .venv/bin/prtkit view {_shown(out / 'bunny_interreflected.glb')} "
            f"--light {_shown(env_map)}"
        )
        print("Likewise the dynamic scene (drag the balls and the lamp) and the lightmapped room:")
        for p in (dyn / "dynamic_scene_view.glb", room / "room_prt.glb"):
            print(f"  .venv/bin/prtkit view {_shown(p)} --light {_shown(env_map)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
