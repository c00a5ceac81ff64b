// prtkit_probes.glsl -- probe grids (docs/probes.md), after prtkit.glsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_probes.glsl", order) gives #version, the defines, prtkit.glsl and this.
// The same names and layouts as prtkit_probes.h and prtkit_probes.wgsl; the arrays are the engine layout's:
//   binding 23  prtProbeSH[(p * n*n + k) * 3 + c]     incident radiance SH per probe ("sh")
//   binding 24  prtProbePositions[p * 3 + a]          where each probe was baked ("positions")
//   binding 25  prtProbeDepth[(p * S*S + t) * 2 + m]  mean, mean square hit distance per octahedral texel ("depth")
//   binding 26  prtProbeValid                         the "valid" bytes as they lie in the buffer, 4 per uint
//   binding 27  uniform PrtProbeGrid (std140): prtProbeLo, prtProbeHi (xyz), prtProbeCounts (xyz; w: depth
//               size S), prtProbeLeak (x: 0 none, 1 validity, 2 Chebyshev), prtProbeFactors[2] (A_l, bands 0..7)
//   binding 28  prtProbeTransfer[(p * n*n + i) * n*n + j]  the bake's matrices (the relight kernel)
//   binding 7, 8  prtNormals, prtPositions: the points the shading kernel shades; binding 6 prtRadiance: its output
// To build a kernel as main(): define PRT_COMPUTE and PRT_PROBE_RELIGHT_KERNEL or PRT_PROBE_SHADE_KERNEL.

layout(std430, binding = 23) readonly buffer PrtProbeSH { float prtProbeSH[]; };
layout(std430, binding = 24) readonly buffer PrtProbePositions { float prtProbePositions[]; };
layout(std430, binding = 25) readonly buffer PrtProbeDepth { float prtProbeDepth[]; };
layout(std430, binding = 26) readonly buffer PrtProbeValid { uint prtProbeValid[]; };
layout(std140, binding = 27) uniform PrtProbeGrid {
    vec4 prtProbeLo;
    vec4 prtProbeHi;
    uvec4 prtProbeCounts;
    uvec4 prtProbeLeak;
    vec4 prtProbeFactors[2];
};
layout(std430, binding = 28) readonly buffer PrtProbeTransfer { float prtProbeTransfer[]; };

bool prtProbeIsValid(uint p) {
    return ((prtProbeValid[p / 4u] >> (8u * (p % 4u))) & 0xffu) != 0u;
}

// The octahedral texel (row-major v * S + u) of unit direction d, about +Y.
uint prtProbeOctTexel(vec3 d, uint size) {
    float a = abs(d.x) + abs(d.y) + abs(d.z);
    vec2 uv = d.xz / a;
    if (d.y < 0.0) {
        uv = (1.0 - abs(uv.yx)) * mix(vec2(-1.0), vec2(1.0), greaterThanEqual(uv, vec2(0.0)));
    }
    ivec2 t = clamp(ivec2((uv + 1.0) * 0.5 * float(size)), ivec2(0), ivec2(int(size) - 1));
    return uint(t.y) * size + uint(t.x);
}

// The 8 probes around x and their normalised weights (leak-aware; the wrap term when useNormal).
void prtProbeWeights(vec3 x, vec3 normal, bool useNormal, out uint rows[8], out float w[8]) {
    uvec3 counts = prtProbeCounts.xyz;
    vec3 lo = prtProbeLo.xyz, cell = (prtProbeHi.xyz - lo) / vec3(counts);
    vec3 g = clamp(mix(vec3(0.0), (x - lo) / cell - 0.5, greaterThan(cell, vec3(0.0))), vec3(0.0), vec3(counts) - 1.0);
    uvec3 i0 = min(uvec3(floor(g)), max(counts, uvec3(2u)) - 2u);
    vec3 f = g - vec3(i0);
    uvec3 i1 = min(i0 + 1u, counts - 1u);
    uint size = prtProbeCounts.w;
    float total = 0.0;
    for (uint c = 0u; c < 8u; ++c) {
        bvec3 bits = bvec3((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u);
        uvec3 ix = mix(i0, i1, bits);
        vec3 wf = mix(1.0 - f, f, bits);
        float wc = wf.x * wf.y * wf.z;
        uint r = (ix.x * counts.y + ix.y) * counts.z + ix.z;
        if (prtProbeLeak.x != 0u && !prtProbeIsValid(r)) {
            wc = 0.0;
        }
        if (prtProbeLeak.x == 2u) {
            vec3 d = x - vec3(prtProbePositions[3u * r], prtProbePositions[3u * r + 1u], prtProbePositions[3u * r + 2u]);
            float dist = length(d);
            vec3 unit = dist > 0.0 ? d / dist : vec3(0.0, 1.0, 0.0);
            uint m = 2u * (r * size * size + prtProbeOctTexel(unit, size));
            float mu = prtProbeDepth[m];
            float variance = max(prtProbeDepth[m + 1u] - mu * mu, (mu / 50.0) * (mu / 50.0) + 1e-12);
            float cheb = dist > mu ? variance / (variance + (dist - mu) * (dist - mu)) : 1.0;
            wc *= cheb * cheb * cheb;
            if (useNormal) {
                float h = (1.0 - dot(unit, normal)) * 0.5;
                wc *= h * h + 0.2;
            }
        }
        rows[c] = r;
        w[c] = wc;
        total += wc;
    }
    for (uint c = 0u; c < 8u; ++c) {
        w[c] = total > 0.0 ? w[c] / total : 0.0;
    }
}

// L(x): the weighted sum of the 8 probes' incident SH.
void prtProbeInterpolate(uint rows[8], float w[8], out vec3 l[PRT_N2]) {
    for (uint k = 0u; k < uint(PRT_N2); ++k) {
        vec3 s = vec3(0.0);
        for (uint c = 0u; c < 8u; ++c) {
            uint e = 3u * (rows[c] * uint(PRT_N2) + k);
            s += w[c] * vec3(prtProbeSH[e], prtProbeSH[e + 1u], prtProbeSH[e + 2u]);
        }
        l[k] = s;
    }
}

// Irradiance E = sum_k A_l L_k y_k(n) (Ramamoorthi & Hanrahan 2001), n normalised here.
vec3 prtProbeIrradiance(vec3 l[PRT_N2], vec3 normal) {
    float y[PRT_N2];
    prtEvalSH(normalize(normal), y);
    vec3 e = vec3(0.0);
    for (uint band = 0u; band < uint(PRT_ORDER); ++band) {
        float a = prtProbeFactors[band / 4u][band % 4u];
        for (uint k = band * band; k < (band + 1u) * (band + 1u); ++k) {
            e += a * l[k] * y[k];
        }
    }
    return e;
}

// The irradiance at x with unit normal n from the grid.
vec3 prtProbeShade(vec3 x, vec3 normal) {
    uint rows[8];
    float w[8];
    vec3 l[PRT_N2];
    prtProbeWeights(x, normal, true, rows, w);
    prtProbeInterpolate(rows, w, l);
    return prtProbeIrradiance(l, normal);
}

#if defined(PRT_COMPUTE) && (defined(PRT_PROBE_RELIGHT_KERNEL) || defined(PRT_PROBE_SHADE_KERNEL))
layout(local_size_x = PRT_WORKGROUP) in;
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(prtRadiance.length()) / 3u) {
        return;
    }
#ifdef PRT_PROBE_RELIGHT_KERNEL
    // Relight: row i = p * n*n + k of the incident SH, (M_p L)_k.
    vec3 b = vec3(0.0);
    for (uint j = 0u; j < uint(PRT_N2); ++j) {
        b += prtProbeTransfer[i * uint(PRT_N2) + j] * vec3(prtLight[3u * j], prtLight[3u * j + 1u], prtLight[3u * j + 2u]);
    }
#else
    // Shading: the irradiance at point i (prtPositions, prtNormals).
    vec3 b = prtProbeShade(vec3(prtPositions[3u * i], prtPositions[3u * i + 1u], prtPositions[3u * i + 2u]),
                           vec3(prtNormals[3u * i], prtNormals[3u * i + 1u], prtNormals[3u * i + 2u]));
#endif
    prtRadiance[3u * i] = b.r;
    prtRadiance[3u * i + 1u] = b.g;
    prtRadiance[3u * i + 2u] = b.b;
}
#endif
