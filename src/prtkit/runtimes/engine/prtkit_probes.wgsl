// prtkit_probes.wgsl -- probe grids (docs/probes.md), after prtkit.wgsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_probes.wgsl", order) gives the constants, prtkit.wgsl and this.
// The same names and layouts as prtkit_probes.h; the arrays are the engine layout's (NAME.engine.bin):
//   binding 23  prtProbeSH[(p * n*n + k) * 3 + c]     incident radiance SH per probe ("sh")
//   binding 24  prtProbePositions[p * 3 + a]          where each probe was baked ("positions")
//   binding 25  prtProbeDepth[(p * S*S + t) * 2 + m]  mean, mean square hit distance per octahedral texel ("depth")
//   binding 26  prtProbeValid                         the "valid" bytes as they lie in the buffer, 4 per u32
//   binding 27  uniform prtProbeGrid: lo, hi (xyz), counts (xyz; w: depth size S), leak (x: 0 none, 1 validity,
//               2 Chebyshev), factors0/1 (the irradiance factors A_l of bands 0..3, 4..7)
//   binding 28  prtProbeTransfer[(p * n*n + i) * n*n + j]  the bake's matrices (prtProbeRelightKernel)
//   binding 7, 8  prtNormals, prtPositions: the points the shading kernel shades; binding 6 prtRadiance: its output
// Probe p = (i * NY + j) * NZ + k.  Shading is prtkit.kinds.probes.shade's (see prtkit_probes.h).

struct PrtProbeGrid {
    lo: vec4<f32>,
    hi: vec4<f32>,
    counts: vec4<u32>,
    leak: vec4<u32>,
    factors0: vec4<f32>,
    factors1: vec4<f32>,
};

@group(0) @binding(23) var<storage, read> prtProbeSH: array<f32>;
@group(0) @binding(24) var<storage, read> prtProbePositions: array<f32>;
@group(0) @binding(25) var<storage, read> prtProbeDepth: array<f32>;
@group(0) @binding(26) var<storage, read> prtProbeValid: array<u32>;
@group(0) @binding(27) var<uniform> prtProbeGrid: PrtProbeGrid;
@group(0) @binding(28) var<storage, read> prtProbeTransfer: array<f32>;

struct PrtProbeWeights {
    rows: array<u32, 8>,
    w: array<f32, 8>,
};

fn prtProbeIsValid(p: u32) -> bool {
    return ((prtProbeValid[p / 4u] >> (8u * (p % 4u))) & 0xffu) != 0u;
}

// The octahedral texel (row-major v * S + u) of unit direction d, about +Y.
fn prtProbeOctTexel(d: vec3<f32>, size: u32) -> u32 {
    let a = abs(d.x) + abs(d.y) + abs(d.z);
    var uv = vec2<f32>(d.x, d.z) / a;
    if (d.y < 0.0) {
        let s = select(vec2<f32>(-1.0), vec2<f32>(1.0), uv >= vec2<f32>(0.0));
        uv = (vec2<f32>(1.0) - abs(uv.yx)) * s;
    }
    let t = clamp(vec2<i32>((uv + 1.0) * 0.5 * f32(size)), vec2<i32>(0), vec2<i32>(i32(size) - 1));
    return u32(t.y) * size + u32(t.x);
}

// The 8 probes around x and their normalised weights (leak-aware; the wrap term when useNormal).
fn prtProbeWeights(x: vec3<f32>, normal: vec3<f32>, useNormal: bool) -> PrtProbeWeights {
    var out: PrtProbeWeights;
    let counts = prtProbeGrid.counts.xyz;
    let lo = prtProbeGrid.lo.xyz;
    let cell = (prtProbeGrid.hi.xyz - lo) / vec3<f32>(counts);
    let top = vec3<f32>(counts) - 1.0;
    let g = clamp(select(vec3<f32>(0.0), (x - lo) / cell - 0.5, cell > vec3<f32>(0.0)), vec3<f32>(0.0), top);
    let i0 = min(vec3<u32>(floor(g)), max(counts, vec3<u32>(2u)) - 2u);
    let f = g - vec3<f32>(i0);
    let i1 = min(i0 + 1u, counts - 1u);
    let leak = prtProbeGrid.leak.x;
    let size = prtProbeGrid.counts.w;
    var total = 0.0;
    for (var c = 0u; c < 8u; c++) {
        let bits = vec3<bool>((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u);
        let ix = select(i0, i1, bits);
        let wf = select(1.0 - f, f, bits);
        var w = wf.x * wf.y * wf.z;
        let r = (ix.x * counts.y + ix.y) * counts.z + ix.z;
        if (leak != 0u && !prtProbeIsValid(r)) {
            w = 0.0;
        }
        if (leak == 2u) {
            let d = x - vec3<f32>(prtProbePositions[3u * r], prtProbePositions[3u * r + 1u], prtProbePositions[3u * r + 2u]);
            let dist = length(d);
            let unit = select(vec3<f32>(0.0, 1.0, 0.0), d / dist, dist > 0.0);
            let m = 2u * (r * size * size + prtProbeOctTexel(unit, size));
            let mu = prtProbeDepth[m];
            let variance = max(prtProbeDepth[m + 1u] - mu * mu, (mu / 50.0) * (mu / 50.0) + 1e-12);
            var cheb = 1.0;
            if (dist > mu) {
                cheb = variance / (variance + (dist - mu) * (dist - mu));
            }
            w *= cheb * cheb * cheb;
            if (useNormal) {
                let h = (1.0 - dot(unit, normal)) * 0.5;
                w *= h * h + 0.2;
            }
        }
        out.rows[c] = r;
        out.w[c] = w;
        total += w;
    }
    for (var c = 0u; c < 8u; c++) {
        out.w[c] = select(0.0, out.w[c] / total, total > 0.0);
    }
    return out;
}

// L(x): the weighted sum of the 8 probes' incident SH.
fn prtProbeInterpolate(pw: PrtProbeWeights) -> array<vec3<f32>, PRT_N2> {
    var l: array<vec3<f32>, PRT_N2>;
    for (var k = 0u; k < PRT_N2; k++) {
        var s = vec3<f32>(0.0);
        for (var c = 0u; c < 8u; c++) {
            let e = 3u * (pw.rows[c] * PRT_N2 + k);
            s += pw.w[c] * vec3<f32>(prtProbeSH[e], prtProbeSH[e + 1u], prtProbeSH[e + 2u]);
        }
        l[k] = s;
    }
    return l;
}

// Irradiance E = sum_k A_l L_k y_k(n) (Ramamoorthi & Hanrahan 2001), n normalised here.
fn prtProbeIrradiance(l: array<vec3<f32>, PRT_N2>, normal: vec3<f32>) -> vec3<f32> {
    let y = prtEvalSH(normalize(normal));
    var e = vec3<f32>(0.0);
    for (var band = 0u; band < PRT_ORDER; band++) {
        var a: f32;
        if (band < 4u) {
            a = prtProbeGrid.factors0[band];
        } else {
            a = prtProbeGrid.factors1[band - 4u];
        }
        for (var k = band * band; k < (band + 1u) * (band + 1u); k++) {
            e += a * l[k] * y[k];
        }
    }
    return e;
}

// The irradiance at x with unit normal n from the grid.
fn prtProbeShade(x: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {
    return prtProbeIrradiance(prtProbeInterpolate(prtProbeWeights(x, normal, true)), normal);
}

// Relight: prtRadiance[(p * n*n + i) * 3 + c] = (M_p L)_i,c, one invocation per probe row (p, i).
@compute @workgroup_size(64)
fn prtProbeRelightKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    let row = gid.x;
    if (row >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    var s = vec3<f32>(0.0);
    for (var j = 0u; j < PRT_N2; j++) {
        s += prtProbeTransfer[row * PRT_N2 + j] * prtLightCoeff(j);
    }
    prtStoreRadiance(row, s);
}

// Shading: the irradiance at point i (prtPositions, prtNormals) into prtRadiance[i * 3 + c].
@compute @workgroup_size(64)
fn prtProbeShadeKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    let x = vec3<f32>(prtPositions[3u * i], prtPositions[3u * i + 1u], prtPositions[3u * i + 2u]);
    let n = vec3<f32>(prtNormals[3u * i], prtNormals[3u * i + 1u], prtNormals[3u * i + 2u]);
    prtStoreRadiance(i, prtProbeShade(x, n));
}
