// The GLSL ES 3.00 of the page's rasterised self-shadow (Kautz, Lehtinen & Aila 2004), the GPU twin of
// prtkit.transfer.hemi_raster's kernel (docs/ldprt.md, "Animated self-shadow by rasterisation"):
//
//  * SETUP, per (receiver v, triangle t) pair, then RASTER, six vertices a pair: a quad over the part of v's
//    32 x 32 tile of the mask atlas that the triangle can cover.  Seen from v's origin in its local frame, t is the spherical triangle of the half-spaces w . e_i >= 0
//    (e_i = s (a x b), s = sign det); a cell is blocked when its centre's direction passes all three.  A
//    triangle under about three cells across (all corners above the horizon, corners 7.5/32 rad apart at
//    most) tests the cells of its corners' box in the square, one cell around, with the exact planes; any
//    other tests the whole tile with each plane quantised to the centre of its 128 x 128 octahedral bin,
//    which is what a row of hemi_grid's LUT holds, over the box of that region (regionBox).  So the masks are
//    hemi_raster's, to float32 rounding.
//  * REDUCE: per vertex and vec4 of coefficients, the sum over the unblocked cells, in cell order, of the
//    SH table's rows (the local-frame transfer).
//  * SHADE: per vertex, B = sum_s T_local(F^T d_s) W[s] (ldprt_raster_math.projectionSamples: the world
//    transfer dotted with the light, no rotation matrix), times the bake's albedo.
//  * DRAW: the skinned positions and that radiance per vertex, into prt.frag.
import { ES300_PRECISION, resolveIncludes } from "../../core/shaders";
import { HEMI_SIZE, LUT_SIZE } from "./ldprt_raster_math.js";

const head = (defines: Record<string, number | string>) =>
  ES300_PRECISION + Object.entries(defines).map(([k, v]) => `#define ${k} ${v}\n`).join("") + `#define SIDE ${HEMI_SIZE}\n`;

const FETCH = `
vec4 prtTexel(highp sampler2D tex, int width, int t) {
    return texelFetch(tex, ivec2(t % width, t / width), 0);
}
`;

/** A pass over a whole target: the clip-space square. */
export const QUAD_VERT = `${ES300_PRECISION}
in vec3 position;
void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }
`;

/** SETUP: per pair (a texel of uPairs), its three edge planes and its cell box, into four targets. */
export function setupFrag(): string {
  return `${head({ LUT: LUT_SIZE })}${FETCH}
uniform highp sampler2D uPos;    // skinned positions, a texel a vertex
uniform highp sampler2D uFrame;  // 4 texels a vertex: origin, then the local frame's columns
uniform highp sampler2D uFaces;  // corner indices, a texel a triangle
uniform highp sampler2D uPairs;  // (receiver, triangle) a texel
uniform int uPosWidth;
uniform int uFrameWidth;
uniform int uFaceWidth;
uniform int uPairWidth;
uniform int uCount;
layout(location = 0) out vec4 oE0;  // e0, receiver
layout(location = 1) out vec4 oE1;
layout(location = 2) out vec4 oE2;
layout(location = 3) out vec4 oBox;  // cells lo.xy, hi.xy (lo > hi: nothing)
const float PI = 3.14159265358979;

// hemi_raster._square_uv: square coordinates of a direction about +Y (the inverse concentric map), from
// its point (dx, dz) on the unit disk
vec2 diskToSquare(float dx, float dz) {
    float rho = sqrt(dx * dx + dz * dz);
    if (rho < 1e-12) return vec2(0.5);
    float th = atan(dz, dx);
    float a, b, phi;
    if (abs(dx) >= abs(dz)) {
        if (dx >= 0.0) { a = rho; phi = th; } else { a = -rho; phi = th > 0.0 ? th - PI : th + PI; }
        b = a * phi / (0.25 * PI);
    } else {
        if (dz >= 0.0) { b = rho; phi = th; } else { b = -rho; phi = th + PI; }
        a = (0.5 * PI - phi) * b / (0.25 * PI);
    }
    return vec2(0.5 * (a + 1.0), 0.5 * (b + 1.0));
}

vec2 squareUV(vec3 w) {
    float s = sqrt(1.0 + w.y);
    return diskToSquare(w.x / s, w.z / s);
}

// Wrapped to (-pi, pi].
float wrapAngle(float a) {
    return a - 2.0 * PI * floor((a + PI) / (2.0 * PI));
}

// The cells (lo..hi) that can hold the centre of a direction w with e_k . w >= 0 (k = 0..2) above the horizon:
// the region's corners are the cone's edges (E^-1's columns); clipped at the horizon, its boundary's
// azimuths (monotone along each arc) and heights (concave along an arc; the great circle's top if it lies on
// it) bound it in polar form, and the concentric map takes that annulus sector to a box, read off at its
// ends and the square's corners.  One cell of margin for rounding.  False: empty (nothing to draw); a
// degenerate cone gives the whole tile.
bool regionBox(vec3 e0, vec3 e1, vec3 e2, out ivec2 lo, out ivec2 hi) {
    lo = ivec2(0);
    hi = ivec2(SIDE - 1);
    float dE = dot(e0, cross(e1, e2));
    if (!(abs(dE) > 1e-5 * length(e0) * length(e1) * length(e2))) return true;
    vec3 q[3];
    q[0] = normalize(cross(e1, e2) / dE);
    q[1] = normalize(cross(e2, e0) / dE);
    q[2] = normalize(cross(e0, e1) / dE);
    vec3 p[4];
    bool horizon[4];
    int np = 0;
    for (int i = 0; i < 3; ++i) {
        vec3 A = q[i], B = q[i == 2 ? 0 : i + 1];
        bool ain = A.y >= 0.0, bin = B.y >= 0.0;
        if (ain) { p[np] = A; horizon[np] = false; np++; }
        if (ain != bin) { p[np] = normalize(abs(A.y) * B + abs(B.y) * A); horizon[np] = ain; np++; }
    }
    if (np == 0) return false;
    float ymin = 1.0, ymax = 0.0;
    float phi0 = atan(p[0].z, p[0].x), dmin = 0.0, dmax = 0.0;
    for (int i = 0; i < 4; ++i) {
        if (i >= np) break;
        vec3 A = p[i], B = p[i + 1 >= np ? 0 : i + 1];
        float d = wrapAngle(atan(A.z, A.x) - phi0);
        dmin = min(dmin, d);
        dmax = max(dmax, d);
        if (horizon[i]) {
            ymin = 0.0;
            continue;
        }
        ymin = min(ymin, min(A.y, B.y));
        ymax = max(ymax, max(A.y, B.y));
        vec3 m = cross(A, B);
        float ml = length(m);
        if (ml > 1e-12) {
            m /= ml;
            vec3 top = vec3(0.0, 1.0, 0.0) - m.y * m;  // the great circle's highest point, if on the arc
            if (dot(cross(A, top), m) >= 0.0 && dot(cross(top, B), m) >= 0.0) ymax = max(ymax, sqrt(max(1.0 - m.y * m.y, 0.0)));
        }
    }
    float r1 = sqrt(max(1.0 - ymax, 0.0)), r2 = sqrt(max(1.0 - ymin, 0.0));
    vec2 bmin, bmax;
    float tol = 1e-5 * (length(e0) + length(e1) + length(e2));
    if (e0.y >= -tol && e1.y >= -tol && e2.y >= -tol) {  // the normal is (about) inside: every azimuth
        bmin = vec2(0.5 - 0.5 * r2);
        bmax = vec2(0.5 + 0.5 * r2);
    } else {
        bmin = vec2(1.0);
        bmax = vec2(0.0);
        for (int k = 0; k < 6; ++k) {
            float ph = k == 0 ? phi0 + dmin : (k == 1 ? phi0 + dmax : 0.25 * PI + float(k - 2) * 0.5 * PI);
            if (k >= 2) {
                float d = wrapAngle(ph - phi0);
                if (d <= dmin || d >= dmax) continue;
            }
            vec2 s1 = diskToSquare(r1 * cos(ph), r1 * sin(ph)), s2 = diskToSquare(r2 * cos(ph), r2 * sin(ph));
            bmin = min(bmin, min(s1, s2));
            bmax = max(bmax, max(s1, s2));
        }
    }
    if (!(bmin.x <= bmax.x && bmin.y <= bmax.y)) return true;  // NaN: the whole tile
    lo = clamp(ivec2(floor(bmin * float(SIDE))) - 1, 0, SIDE - 1);
    hi = clamp(ivec2(floor(bmax * float(SIDE))) + 1, 0, SIDE - 1);
    return true;
}

// The unit normal at the centre of m's octahedral bin (hemi_grid.octa_bin, octa_centres): a LUT row's plane
vec3 octaCentre(vec3 m) {
    float n1 = max(abs(m.x) + abs(m.y) + abs(m.z), 1e-30);
    float x = m.x / n1, y = m.y / n1;
    if (m.z < 0.0) {
        float x2 = (1.0 - abs(y)) * (x >= 0.0 ? 1.0 : -1.0);
        y = (1.0 - abs(x)) * (y >= 0.0 ? 1.0 : -1.0);
        x = x2;
    }
    float L = float(LUT);
    float fx = (min(floor(0.5 * (x + 1.0) * L), L - 1.0) + 0.5) / L * 2.0 - 1.0;
    float fy = (min(floor(0.5 * (y + 1.0) * L), L - 1.0) + 0.5) / L * 2.0 - 1.0;
    float fz = 1.0 - abs(fx) - abs(fy);
    if (fz < 0.0) {
        float x3 = (1.0 - abs(fy)) * sign(fx);
        fy = (1.0 - abs(fx)) * sign(fy);
        fx = x3;
    }
    return normalize(vec3(fx, fy, fz));
}

void main() {
    ivec2 pp = ivec2(gl_FragCoord.xy);
    int i = pp.y * uPairWidth + pp.x;
    if (i >= uCount) discard;
    vec2 pair = prtTexel(uPairs, uPairWidth, i).xy;
    int v = int(pair.x + 0.5), t = int(pair.y + 0.5);
    vec3 o = prtTexel(uFrame, uFrameWidth, 4 * v).xyz;
    vec3 c0 = prtTexel(uFrame, uFrameWidth, 4 * v + 1).xyz;
    vec3 c1 = prtTexel(uFrame, uFrameWidth, 4 * v + 2).xyz;
    vec3 c2 = prtTexel(uFrame, uFrameWidth, 4 * v + 3).xyz;
    vec3 ids = prtTexel(uFaces, uFaceWidth, t).xyz;
    vec3 d0 = prtTexel(uPos, uPosWidth, int(ids.x + 0.5)).xyz - o;
    vec3 d1 = prtTexel(uPos, uPosWidth, int(ids.y + 0.5)).xyz - o;
    vec3 d2 = prtTexel(uPos, uPosWidth, int(ids.z + 0.5)).xyz - o;
    vec3 l0 = vec3(dot(c0, d0), dot(c1, d0), dot(c2, d0));
    vec3 l1 = vec3(dot(c0, d1), dot(c1, d1), dot(c2, d1));
    vec3 l2 = vec3(dot(c0, d2), dot(c1, d2), dot(c2, d2));
    float det = dot(l0, cross(l1, l2));
    oE0 = vec4(0.0, 0.0, 0.0, float(v));
    oE1 = vec4(0.0);
    oE2 = vec4(0.0);
    oBox = vec4(1.0, 1.0, 0.0, 0.0);  // nothing
    if (det == 0.0) return;
    float s = det > 0.0 ? 1.0 : -1.0;
    vec3 e0 = s * cross(l0, l1), e1 = s * cross(l1, l2), e2 = s * cross(l2, l0);
    vec3 u0 = l0 / length(l0), u1 = l1 / length(l1), u2 = l2 / length(l2);
    float cosSmall = cos(7.5 / float(SIDE));
    bool small = l0.y > 0.0 && l1.y > 0.0 && l2.y > 0.0
        && dot(u0, u1) >= cosSmall && dot(u1, u2) >= cosSmall && dot(u2, u0) >= cosSmall;
    ivec2 lo = ivec2(0), hi = ivec2(SIDE - 1);
    if (small) {
        ivec2 a = clamp(ivec2(squareUV(u0) * float(SIDE)), 0, SIDE - 1);
        ivec2 b = clamp(ivec2(squareUV(u1) * float(SIDE)), 0, SIDE - 1);
        ivec2 c = clamp(ivec2(squareUV(u2) * float(SIDE)), 0, SIDE - 1);
        lo = max(min(min(a, b), c) - 1, 0);
        hi = min(max(max(a, b), c) + 1, SIDE - 1);
    } else {
        e0 = octaCentre(e0);
        e1 = octaCentre(e1);
        e2 = octaCentre(e2);
        if (!regionBox(e0, e1, e2, lo, hi)) return;
    }
    oE0 = vec4(e0, float(v));
    oE1 = vec4(e1, 0.0);
    oE2 = vec4(e2, 0.0);
    oBox = vec4(vec2(lo), vec2(hi));
}
`;
}

/** RASTER: vertices 6i .. 6i+5 draw pair i of the setup targets, a quad over its box in its receiver's tile
 * (one plain draw: SwiftShader runs an instanced draw instance by instance, at a cost each). */
export function rasterVert(): string {
  return `${head({})}${FETCH}
uniform highp sampler2D uE0;
uniform highp sampler2D uE1;
uniform highp sampler2D uE2;
uniform highp sampler2D uBox;
uniform int uPairWidth;
uniform int uFirst;
uniform int uTilesX;
uniform vec2 uAtlas;
flat out vec3 vE0;
flat out vec3 vE1;
flat out vec3 vE2;
flat out ivec2 vTile;
const vec2 CORNERS[6] = vec2[6](vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(1.0, 1.0), vec2(0.0, 0.0), vec2(1.0, 1.0), vec2(0.0, 1.0));
void main() {
    int i = gl_VertexID / 6;
    vec4 a = prtTexel(uE0, uPairWidth, i), box = prtTexel(uBox, uPairWidth, i);
    if (box.x > box.z) {
        gl_Position = vec4(2.0, 2.0, 2.0, 1.0);  // outside the target: nothing drawn
        return;
    }
    int local = int(a.w + 0.5) - uFirst;
    vTile = ivec2(local % uTilesX, local / uTilesX) * SIDE;
    vE0 = a.xyz;
    vE1 = prtTexel(uE1, uPairWidth, i).xyz;
    vE2 = prtTexel(uE2, uPairWidth, i).xyz;
    vec2 pix = vec2(vTile) + mix(box.xy, box.zw + 1.0, CORNERS[gl_VertexID - 6 * i]);
    gl_Position = vec4(pix / uAtlas * 2.0 - 1.0, 0.0, 1.0);
}
`;
}

export function rasterFrag(): string {
  return `${head({})}
uniform highp sampler2D uDirs;  // cell centres, texel (i, j) for cell i * SIDE + j
flat in vec3 vE0;
flat in vec3 vE1;
flat in vec3 vE2;
flat in ivec2 vTile;
layout(location = 0) out vec4 fragColor;
void main() {
    vec3 w = texelFetch(uDirs, ivec2(gl_FragCoord.xy) - vTile, 0).xyz;
    if (dot(vE0, w) < 0.0 || dot(vE1, w) < 0.0 || dot(vE2, w) < 0.0) discard;
    fragColor = vec4(1.0);
}
`;
}

export function reduceFrag(quads: number): string {
  return `${head({ QUADS: quads })}
uniform highp sampler2D uMask;   // the atlas: a tile a vertex from uFirst, uTilesX tiles a row
uniform highp sampler2D uTable;  // texel (q, c): the cell c's integrals of Y_4q..4q+3 cos / pi
uniform int uWidth;
uniform int uFirst;
uniform int uCount;
uniform int uTilesX;
layout(location = 0) out vec4 fragColor;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    int idx = p.y * uWidth + p.x, v = idx / QUADS, q = idx - v * QUADS;
    if (v < uFirst || v >= uFirst + uCount) discard;
    int local = v - uFirst;
    ivec2 tile = ivec2(local % uTilesX, local / uTilesX) * SIDE;
    vec4 acc = vec4(0.0);
    for (int i = 0; i < SIDE; ++i) {
        for (int j = 0; j < SIDE; ++j) {
            if (texelFetch(uMask, tile + ivec2(i, j), 0).r < 0.5) acc += texelFetch(uTable, ivec2(q, i * SIDE + j), 0);
        }
    }
    fragColor = acc;
}
`;
}

/** The shade pass: `dirs` the sample directions (count x 3) written into the shader as constants. */
export function shadeFrag(order: number, dirs: Float64Array, count: number): string {
  const n2 = order * order, quads = Math.ceil(n2 / 4);
  const list = Array.from({ length: count }, (_, s) => `vec3(${[0, 1, 2].map((k) => dirs[3 * s + k].toPrecision(17)).join(", ")})`);
  const unpack = Array.from({ length: quads }, (_, q) => {
    const lines = [`    tq = prtTexel(uT, uTWidth, v * ${quads} + ${q});`];
    for (let e = 0; e < 4 && 4 * q + e < n2; e++) lines.push(`    T[${4 * q + e}] = tq.${"xyzw"[e]};`);
    return lines.join("\n");
  }).join("\n");
  return `${head({ PRT_ORDER: order })}
#define NS ${count}
${resolveIncludes("prtkit.glsl")}
${FETCH}
uniform highp sampler2D uT;       // local transfer, ${quads} texels a vertex
uniform highp sampler2D uFrame;
uniform highp sampler2D uAlbedo;  // a texel a vertex
uniform int uTWidth;
uniform int uFrameWidth;
uniform int uAlbedoWidth;
uniform int uWidth;
uniform int uCount;
uniform vec3 uSampleLight[NS];
const vec3 DIRS[NS] = vec3[NS](${list.join(",\n    ")});
layout(location = 0) out vec4 fragColor;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    int v = p.y * uWidth + p.x;
    if (v >= uCount) discard;
    float T[PRT_N2];
    vec4 tq;
${unpack}
    vec3 c0 = prtTexel(uFrame, uFrameWidth, 4 * v + 1).xyz;
    vec3 c1 = prtTexel(uFrame, uFrameWidth, 4 * v + 2).xyz;
    vec3 c2 = prtTexel(uFrame, uFrameWidth, 4 * v + 3).xyz;
    vec3 rad = vec3(0.0);
    float y[PRT_N2];
    for (int s = 0; s < NS; ++s) {
        vec3 d = DIRS[s];
        prtEvalSH(vec3(dot(c0, d), dot(c1, d), dot(c2, d)), y);
        float t = 0.0;
        for (int k = 0; k < PRT_N2; ++k) t += T[k] * y[k];
        rad += t * uSampleLight[s];
    }
    fragColor = vec4(rad * prtTexel(uAlbedo, uAlbedoWidth, v).rgb, 1.0);
}
`;
}

export function drawVert(): string {
  return `${head({})}${FETCH}
uniform mat4 uViewProj;
uniform highp sampler2D uPos;
uniform highp sampler2D uRadiance;
uniform int uPosWidth;
uniform int uRadWidth;
out vec3 vRadiance;
void main() {
    vRadiance = prtTexel(uRadiance, uRadWidth, gl_VertexID).rgb;
    gl_Position = uViewProj * vec4(prtTexel(uPos, uPosWidth, gl_VertexID).xyz, 1.0);
}
`;
}
