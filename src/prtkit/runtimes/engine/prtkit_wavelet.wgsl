// prtkit_wavelet.wgsl -- Haar-wavelet bakes (Ng, Ramamoorthi & Hanrahan 2003), after prtkit.wgsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_wavelet.wgsl", 1, channels) gives the constants (PRT_ORDER unused),
// prtkit.wgsl and this.  The same names and layouts as prtkit_wavelet.h (its engine form, by row):
//   binding 17  prtWaveletRowPtr[r]     (V*C + 1) u32: row r = v * C + c holds entries rowptr[r] .. rowptr[r+1]
//   binding 18  prtWaveletCols[e]       u32, the entry's Haar coefficient, ascending in each row
//   binding 19  prtWaveletQ[e]          f32, the quantised value q (int8/int16 ones converted as stored)
//   binding 20  prtWaveletStep[r]       f32, the row's quantisation step
//   binding 21  prtWaveletLightIndex[j] u32, the light's K terms, ascending (prtWaveletTopK in prtkit.h)
//   binding 22  prtWaveletLightValue[j * 3 + c]  f32, their radiance coefficients
//   binding 6   prtRadiance[v * 3 + c]  the kernel's exit radiance
// B[v, c] = step[v C + c'] sum_{i in K} q[v C + c', i] Lhat[i, c]   (c' = c, or 0 for 1-channel transfer)

@group(0) @binding(17) var<storage, read> prtWaveletRowPtr: array<u32>;
@group(0) @binding(18) var<storage, read> prtWaveletCols: array<u32>;
@group(0) @binding(19) var<storage, read> prtWaveletQ: array<f32>;
@group(0) @binding(20) var<storage, read> prtWaveletStep: array<f32>;
@group(0) @binding(21) var<storage, read> prtWaveletLightIndex: array<u32>;
@group(0) @binding(22) var<storage, read> prtWaveletLightValue: array<f32>;

// Row r times the K-term light: the row's columns merged with the light's indices (both ascending).
fn prtWaveletRow(r: u32) -> vec3<f32> {
    var e = prtWaveletRowPtr[r];
    let end = prtWaveletRowPtr[r + 1u];
    let k = arrayLength(&prtWaveletLightIndex);
    var j = 0u;
    var s = vec3<f32>(0.0);
    while (e < end && j < k) {
        let col = prtWaveletCols[e];
        let idx = prtWaveletLightIndex[j];
        if (col < idx) {
            e++;
        } else if (col > idx) {
            j++;
        } else {
            s += prtWaveletQ[e] * vec3<f32>(prtWaveletLightValue[3u * j], prtWaveletLightValue[3u * j + 1u],
                                            prtWaveletLightValue[3u * j + 2u]);
            e++;
            j++;
        }
    }
    return prtWaveletStep[r] * s;
}

// The exit radiance of vertex v.
fn prtWavelet(v: u32) -> vec3<f32> {
    if (PRT_CHANNELS == 1u) {
        return prtWaveletRow(v);
    }
    return vec3<f32>(prtWaveletRow(3u * v).x, prtWaveletRow(3u * v + 1u).y, prtWaveletRow(3u * v + 2u).z);
}

@compute @workgroup_size(64)
fn prtWaveletKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    prtStoreRadiance(gid.x, prtWavelet(gid.x));
}
