"""The engine runtime's texture kind (prtkit_texture.{h,wgsl,glsl,hlsl}, docs/runtime.md): the lightmap of a
texture-space bake from the transfer textures of its .glb, as an engine reads them.

A real bake (an icosphere under a blocker, order 3 RGB and order 4 grey) is written as .glb; the tests read its
``PRTKIT_texture_transfer`` entries and 16-bit PNGs, and compare against prtkit's own relight of the .glb
(``relight_texture_bake`` of ``load_texture_glb``: T . L at the valid texels) and, over every texel (gutters
too), numpy's T . L of the dequantised textures:

* C (C99 and C++17): ``prtTextureTexel`` and the texel loop ``prtRelightTexture``;
* WGSL, GLSL and HLSL: the compute kernel ``prtTextureKernel`` (``prtTextureTexel``) run on lavapipe, and the
  fragment form ``prtTextureUV`` drawn into a W x H float target (WGSL, and the GLSL / HLSL fragment SPIR-V).
"""

from __future__ import annotations

import ctypes

import numpy as np
import pygltflib
import pytest
from engine_build import (
    ERR_CHANNELS,
    ERR_NULL,
    ERR_ORDER,
    OK,
    SZ,
    TOL,
    F,
    I,
    cpu_device,
    dispatch,
    f32,
    fp,
    lib_fixture,
    need_vulkan,
    output,
    read,
    rel,
    spirv,
    storage,
)

from meshes import icosphere
from prtkit.geometry import finish_mesh
from prtkit.kinds.texture import bake_texture_mesh, load_texture_glb, relight_texture_bake, save_texture_glb
from prtkit.kinds.texture.transfer_png import decode_png16
from prtkit.runtimes.engine import source
from prtkit.transfer import BakeOptions

U16PP = ctypes.POINTER(ctypes.POINTER(ctypes.c_uint16))
lib = lib_fixture(
    {
        "prtTextureTexel": [I, I, F, F, F, F, F],
        "prtRelightTexture": [I, I, SZ, SZ, U16PP, F, F, F, F],
    }
)


class Glb:
    """What an engine reads of a texture .glb: order, channels, size, the C*Q textures (uint16 (H, W, 4)) with
    their scale and offset (C*Q, 4), and prtkit's own relight of the file under ``light``."""

    def __init__(self, path, light):
        g = pygltflib.GLTF2().load_binary(str(path))
        ext = g.materials[0].extensions["PRTKIT_texture_transfer"]
        self.order, self.channels = ext["order"], ext["channels"]
        self.w, self.h = ext["texture_size"]
        n2, q = self.order**2, -(-(self.order**2) // 4)
        blob = g.binary_blob()
        entries = ext["textures"]
        assert len(entries) == self.channels * q
        self.textures, scale, offset = [], [], []
        for t, e in enumerate(entries):  # the layout the runtime assumes: entry c * Q + q holds 4q .. 4q+3
            assert e["channel"] == t // q and e["coefficients"] == [
                4 * (t % q) + j if 4 * (t % q) + j < n2 else -1 for j in range(4)
            ]
            view = g.bufferViews[g.images[g.textures[e["index"]].source].bufferView]
            png = blob[view.byteOffset : view.byteOffset + view.byteLength]
            self.textures.append(np.ascontiguousarray(decode_png16(png, (self.w, self.h), path)))
            scale.append(e["scale"])
            offset.append(e["offset"])
        self.scale, self.offset = f32(scale), f32(offset)
        self.light = light
        bake = load_texture_glb(path)
        self.index = bake.texel_index  # (N, 2) column, row of the valid texels
        self.want = relight_texture_bake(bake, light)  # prtkit: T . L at the valid texels, (N, 3)
        # numpy over every texel: the dequantised transfer (H, W, C, n2) dotted with the light.
        s = np.stack(self.textures).astype(np.float64) / 65535.0  # (C*Q, H, W, 4)
        vals = self.offset[:, None, None, :].astype(np.float64) + self.scale[:, None, None, :] * s
        t = (
            vals.reshape(self.channels, q, self.h, self.w, 4)
            .transpose(2, 3, 0, 1, 4)
            .reshape(self.h, self.w, self.channels, 4 * q)[..., :n2]
        )
        t = t[:, :, [0, 0, 0] if self.channels == 1 else [0, 1, 2]]
        self.lightmap = np.einsum("hwck,kc->hwc", t, light.astype(np.float64))

    def at_texels(self, image: np.ndarray) -> np.ndarray:
        """An (H, W, 3) image at the valid texels, (N, 3)."""
        return image[self.index[:, 1], self.index[:, 0]]


@pytest.fixture(scope="module", params=[(3, 3), (4, 1)], ids=["order3-rgb", "order4-grey"])
def glb(request, tmp_path_factory):
    order, channels = request.param
    ico = icosphere(1, 1.0)
    mesh = finish_mesh("ico", ico.positions, ico.faces)
    opt = BakeOptions(mode="shadowed", order=order, rays=16, channels=channels, seed=0)
    albedo = (0.9, 0.6, 0.3) if channels == 3 else None
    bake = bake_texture_mesh(mesh, 32, opt, albedo=albedo, blockers=[icosphere(1, 0.4, (0, 1.3, 0))])
    path = tmp_path_factory.mktemp("texture") / "t.glb"
    save_texture_glb(path, bake)
    rng = np.random.default_rng(5)
    light = rng.uniform(-0.3, 1.0, size=(order * order, 3))
    light[0] = [1.6, 1.2, 0.9]
    return Glb(path, f32(light))


def test_numpy_reads_the_textures_as_prtkit_does(glb):
    """The reference over every texel agrees with prtkit's relight where prtkit has texels."""
    assert rel(glb.at_texels(glb.lightmap), glb.want) < 1e-6


def test_c_lightmap_matches_prtkit(lib, glb):
    ptrs = (ctypes.POINTER(ctypes.c_uint16) * len(glb.textures))(
        *[t.ctypes.data_as(ctypes.POINTER(ctypes.c_uint16)) for t in glb.textures]
    )
    out = np.zeros((glb.h, glb.w, 3), np.float32)
    rc = lib.prtRelightTexture(
        glb.order, glb.channels, glb.w, glb.h, ptrs, fp(glb.scale), fp(glb.offset), fp(glb.light), fp(out)
    )
    assert rc == OK
    assert rel(glb.at_texels(out), glb.want) < TOL
    assert rel(out, glb.lightmap) < TOL
    col, row = glb.index[7]
    s = f32(np.stack([t[row, col] for t in glb.textures]) / 65535.0)
    one = np.zeros(3, np.float32)
    assert (
        lib.prtTextureTexel(glb.order, glb.channels, fp(s), fp(glb.scale), fp(glb.offset), fp(glb.light), fp(one)) == OK
    )
    assert rel(one, glb.want[7]) < TOL


def test_c_refuses_bad_input(lib, glb):
    out = np.full(3, 7.0, np.float32)
    s = f32(np.zeros(12))
    assert lib.prtTextureTexel(0, 3, fp(s), fp(s), fp(s), fp(s), fp(out)) == ERR_ORDER
    assert lib.prtTextureTexel(3, 2, fp(s), fp(s), fp(s), fp(s), fp(out)) == ERR_CHANNELS
    assert lib.prtTextureTexel(3, 3, None, fp(s), fp(s), fp(s), fp(out)) == ERR_NULL
    ptrs = (ctypes.POINTER(ctypes.c_uint16) * 3)()  # NULL textures
    assert lib.prtRelightTexture(2, 3, 1, 1, ptrs, fp(s), fp(s), fp(s), fp(out)) == ERR_NULL
    assert np.all(out == 7.0)


# -- shaders on lavapipe


@pytest.fixture(scope="module")
def device():
    return cpu_device(["texture-format16bit-norm"])


def bindings(device, glb):
    """Group 0 of the texture kind: light, scale, offset, the textures as one rgba16unorm array, a sampler."""
    import wgpu

    tex = device.create_texture(
        size=(glb.w, glb.h, len(glb.textures)),
        format=wgpu.TextureFormat.rgba16unorm,
        usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST,
    )
    for layer, t in enumerate(glb.textures):
        device.queue.write_texture(
            {"texture": tex, "origin": (0, 0, layer)},
            t.tobytes(),
            {"bytes_per_row": glb.w * 8, "rows_per_image": glb.h},
            (glb.w, glb.h, 1),
        )
    sampler = device.create_sampler(mag_filter="linear", min_filter="linear")
    return {
        0: storage(device, glb.light.reshape(-1)),
        13: storage(device, glb.scale.reshape(-1)),
        14: storage(device, glb.offset.reshape(-1)),
        15: tex.create_view(dimension="2d-array"),
        16: sampler,
    }


def run_texture_kernel(device, glb, code, entry):
    b = bindings(device, glb)
    b.pop(16)  # the kernel reads texels, no sampler
    out = output(device, glb.w * glb.h * 3)
    dispatch(device, code, entry, {**b, 6: out}, -(-glb.w * glb.h // 64))
    return read(device, out).reshape(glb.h, glb.w, 3)


def test_wgsl_kernel_matches_prtkit(device, glb):
    code = source("prtkit_texture.wgsl", glb.order, glb.channels)
    got = run_texture_kernel(device, glb, code, "prtTextureKernel")
    assert rel(glb.at_texels(got), glb.want) < TOL
    assert rel(got, glb.lightmap) < TOL


def test_glsl_and_hlsl_kernels_match_prtkit(tmp_path, device, glb):
    need_vulkan(device)
    g = spirv(
        tmp_path,
        source("prtkit_texture.glsl", glb.order, glb.channels),
        "comp",
        defines=["PRT_COMPUTE", "PRT_TEXTURE_KERNEL"],
    )
    h = spirv(
        tmp_path,
        source("prtkit_texture.hlsl", glb.order, glb.channels),
        "comp",
        hlsl_entry="prtTextureKernel",
        defines=["PRT_COMPUTE"],
    )
    for code, entry in ((g, "main"), (h, "prtTextureKernel")):
        got = run_texture_kernel(device, glb, code, entry)
        assert rel(glb.at_texels(got), glb.want) < TOL
        assert rel(got, glb.lightmap) < TOL


WGSL_FRAGMENT = """
@vertex
fn vsMain(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}
@fragment
fn fsMain(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let uv = frag.xy / vec2<f32>(textureDimensions(prtTransferTex));
    return vec4<f32>(prtTextureUV(uv), 1.0);
}
"""

GLSL_FRAGMENT = """
layout(location = 0) out vec4 fragColor;
void main() {
    vec2 uv = gl_FragCoord.xy / vec2(textureSize(PRT_TRANSFER_SAMPLER, 0).xy);
    fragColor = vec4(prtTextureUV(uv), 1.0);
}
"""

HLSL_FRAGMENT = """
float4 psMain(float4 frag : SV_Position) : SV_Target {
    uint w, h, layers;
    prtTransferTex.GetDimensions(w, h, layers);
    return float4(prtTextureUV(frag.xy / float2(w, h)), 1.0);
}
"""


def draw(device, glb, fragment_module, entry) -> np.ndarray:
    """A full-screen triangle into a W x H rgba32float target, one fragment per texel centre: (H, W, 3)."""
    import wgpu

    vs = device.create_shader_module(code=source("prtkit_texture.wgsl", glb.order, glb.channels) + WGSL_FRAGMENT)
    b = bindings(device, glb)
    pipeline = device.create_render_pipeline(
        layout="auto",  # the fragment shader's own: naga reads each language's declared access
        vertex={"module": vs, "entry_point": "vsMain"},
        fragment={"module": fragment_module, "entry_point": entry, "targets": [{"format": "rgba32float"}]},
        primitive={"topology": "triangle-list"},
    )
    entries = []
    for i, res in b.items():
        if isinstance(res, wgpu.GPUBuffer):
            res = {"buffer": res, "offset": 0, "size": res.size}
        entries.append({"binding": i, "resource": res})
    group = device.create_bind_group(layout=pipeline.get_bind_group_layout(0), entries=entries)
    target = device.create_texture(
        size=(glb.w, glb.h, 1),
        format="rgba32float",
        usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC,
    )
    row = glb.w * 16
    buf = device.create_buffer(size=row * glb.h, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.COPY_SRC)
    enc = device.create_command_encoder()
    rp = enc.begin_render_pass(
        color_attachments=[
            {"view": target.create_view(), "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}
        ]
    )
    rp.set_pipeline(pipeline)
    rp.set_bind_group(0, group)
    rp.draw(3)
    rp.end()
    enc.copy_texture_to_buffer(
        {"texture": target}, {"buffer": buf, "bytes_per_row": row, "rows_per_image": glb.h}, (glb.w, glb.h, 1)
    )
    device.queue.submit([enc.finish()])
    return read(device, buf).reshape(glb.h, glb.w, 4)[..., :3]


def test_fragment_forms_sample_the_lightmap(tmp_path, device, glb):
    """prtTextureUV at every texel centre (bilinear weights 1, 0) is the texel's T . L, in all three languages."""
    wgsl = device.create_shader_module(code=source("prtkit_texture.wgsl", glb.order, glb.channels) + WGSL_FRAGMENT)
    got = draw(device, glb, wgsl, "fsMain")
    assert rel(glb.at_texels(got), glb.want) < TOL
    assert rel(got, glb.lightmap) < TOL
    need_vulkan(device)
    g = spirv(tmp_path, source("prtkit_texture.glsl", glb.order, glb.channels) + GLSL_FRAGMENT, "frag")
    h = spirv(
        tmp_path, source("prtkit_texture.hlsl", glb.order, glb.channels) + HLSL_FRAGMENT, "frag", hlsl_entry="psMain"
    )
    for code, entry in ((g, "main"), (h, "psMain")):
        got = draw(device, glb, device.create_shader_module(code=code), entry)
        assert rel(got, glb.lightmap) < TOL, entry
