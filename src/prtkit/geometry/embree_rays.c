/* prtkit's per-ray loops around Embree 4's rtcOccluded1 / rtcIntersect1 (prtkit.geometry.embree_loops).
 *
 * Embree's functions are passed in as pointers (taken from the library embreex bundles), so this file
 * needs neither Embree's headers nor a link to it.  The ray layouts are those of embree4/rtcore_ray.h
 * (RTC_MAX_INSTANCE_LEVEL_COUNT 1); the hit is followed by spare room, so a library built with more
 * instance levels or instance arrays writes into padding, never past the struct.
 *
 * Arithmetic: each direction is (f0 px + f1 py) + f2 pz in float32 and each facing test
 * (n0 dx + n1 dy) + n2 dz in float64, one correctly rounded operation at a time, in that order: the
 * numpy formulas of prtkit.transfer.tracing.Tracer, bit for bit; the probe rays (points x shared
 * directions) those of prtkit.geometry.raycast.point_hits' numpy path, the glossy strata those of numba's
 * prtkit.transfer.wavelet_kernels._glossy_rays (float64, uint64 hashing).  The build must not contract a multiply
 * and an add into an FMA (setup.py passes -ffp-contract=off; no -ffast-math, no -march).
 */
#include <math.h>
#include <stdint.h>

#if defined(_MSC_VER)
#define ALIGN16 __declspec(align(16))
#else
#define ALIGN16 __attribute__((aligned(16)))
#endif

typedef struct ALIGN16 {
  float org_x, org_y, org_z, tnear;
  float dir_x, dir_y, dir_z, time;
  float tfar;
  uint32_t mask, id, flags;
} Ray;

typedef struct ALIGN16 {
  Ray ray;
  float ng_x, ng_y, ng_z, u, v;
  uint32_t prim_id, geom_id, inst_id;
  uint32_t spare[16];
} RayHit;

typedef void (*occluded1_fn)(void *scene, Ray *ray, void *args);
typedef void (*intersect1_fn)(void *scene, RayHit *rayhit, void *args);

#define INVALID 0xFFFFFFFFu

static inline void set_ray(Ray *r, float ox, float oy, float oz, float dx, float dy, float dz, float tfar) {
  r->org_x = ox; r->org_y = oy; r->org_z = oz; r->tnear = 0.0f;
  r->dir_x = dx; r->dir_y = dy; r->dir_z = dz; r->time = 0.0f;
  r->tfar = tfar; r->mask = INVALID; r->id = 0; r->flags = 0;
}

/* The direction of pattern row p in the frame f (row major 3x3): (f0 px + f1 py) + f2 pz per component. */
static inline void direction(const float *f, const float *p, float *dx, float *dy, float *dz) {
  *dx = (f[0] * p[0] + f[1] * p[1]) + f[2] * p[2];
  *dy = (f[3] * p[0] + f[4] * p[1]) + f[5] * p[2];
  *dz = (f[6] * p[0] + f[7] * p[1]) + f[8] * p[2];
}

/* The rays of vertices lo..hi written out: o_out, d_out ((hi - lo) R, 3) float32, vertex-major. */
void prtkit_frame_rays(const float *origins, const float *frames, const float *pattern, int64_t lo, int64_t hi,
                       int64_t R, float *o_out, float *d_out) {
  for (int64_t w = lo; w < hi; w++) {
    const float *f = frames + 9 * w, *o = origins + 3 * w;
    for (int64_t k = 0; k < R; k++) {
      const int64_t i = 3 * ((w - lo) * R + k);
      direction(f, pattern + 3 * k, d_out + i, d_out + i + 1, d_out + i + 2);
      o_out[i] = o[0]; o_out[i + 1] = o[1]; o_out[i + 2] = o[2];
    }
  }
}

/* Rays i < n with origins o[i*os0 + k*os1] and directions d[i*ds0 + k*ds1] (float32 element strides),
 * tfar t[i]: out[i] = 1 where something lies along the ray. */
void prtkit_occluded(occluded1_fn occluded1, void *scene, const float *o, int64_t os0, int64_t os1,
                     const float *d, int64_t ds0, int64_t ds1, const float *t, int64_t n, uint8_t *out) {
  Ray r;
  for (int64_t i = 0; i < n; i++) {
    const float *a = o + i * os0, *b = d + i * ds0;
    set_ray(&r, a[0], a[os1], a[2 * os1], b[0], b[ds1], b[2 * ds1], t[i]);
    occluded1(scene, &r, 0);
    out[i] = r.tfar < 0.0f; /* Embree sets tfar to -inf for an occluded ray */
  }
}

/* Closest hits of the same rays: prim (-1 for a miss, then u = v = 0), barycentrics, the ray's tfar. */
void prtkit_intersect(intersect1_fn intersect1, void *scene, const float *o, int64_t os0, int64_t os1,
                      const float *d, int64_t ds0, int64_t ds1, const float *t, int64_t n, int32_t *prim,
                      float *u, float *v, float *tout) {
  RayHit h;
  for (int64_t i = 0; i < n; i++) {
    const float *a = o + i * os0, *b = d + i * ds0;
    set_ray(&h.ray, a[0], a[os1], a[2 * os1], b[0], b[ds1], b[2 * ds1], t[i]);
    h.prim_id = h.geom_id = h.inst_id = INVALID;
    intersect1(scene, &h, 0);
    if (h.geom_id == INVALID) {
      prim[i] = -1; u[i] = 0.0f; v[i] = 0.0f;
    } else {
      prim[i] = (int32_t)h.prim_id; u[i] = h.u; v[i] = h.v;
    }
    tout[i] = h.ray.tfar;
  }
}

/* The rays of vertices lo..hi, made here: vertex w's origin origins[3w..], direction frames[9w..] (row
 * major 3x3) applied to pattern[3r..] for r < R.  escaped[(w - lo) R + r] = 1 where the ray reaches tfar. */
void prtkit_frame_occluded(occluded1_fn occluded1, void *scene, const float *origins, const float *frames,
                           const float *pattern, int64_t lo, int64_t hi, int64_t R, float tfar,
                           uint8_t *escaped) {
  Ray r;
  for (int64_t w = lo; w < hi; w++) {
    const float *f = frames + 9 * w, *o = origins + 3 * w;
    uint8_t *out = escaped + (w - lo) * R;
    for (int64_t k = 0; k < R; k++) {
      float dx, dy, dz;
      direction(f, pattern + 3 * k, &dx, &dy, &dz);
      set_ray(&r, o[0], o[1], o[2], dx, dy, dz, tfar);
      occluded1(scene, &r, 0);
      out[k] = !(r.tfar < 0.0f);
    }
  }
}

/* The same rays' closest hits, classified: code[(w - lo) R + r] = 0 for a ray that escapes, 1 for a hit on
 * the front of triangle p (n.d < 0 with the unit face normals normals[3p..], float64), 2 for a back hit. */
void prtkit_frame_facing(intersect1_fn intersect1, void *scene, const float *origins, const float *frames,
                         const float *pattern, const double *normals, int64_t lo, int64_t hi, int64_t R,
                         float tfar, uint8_t *code) {
  RayHit h;
  for (int64_t w = lo; w < hi; w++) {
    const float *f = frames + 9 * w, *o = origins + 3 * w;
    uint8_t *out = code + (w - lo) * R;
    for (int64_t k = 0; k < R; k++) {
      float dx, dy, dz;
      direction(f, pattern + 3 * k, &dx, &dy, &dz);
      set_ray(&h.ray, o[0], o[1], o[2], dx, dy, dz, tfar);
      h.prim_id = h.geom_id = h.inst_id = INVALID;
      intersect1(scene, &h, 0);
      if (h.geom_id == INVALID) {
        out[k] = 0;
      } else {
        const double *n = normals + 3 * (int64_t)h.prim_id;
        out[k] = ((n[0] * (double)dx + n[1] * (double)dy) + n[2] * (double)dz < 0.0) ? 1 : 2;
      }
    }
  }
}

/* The closest hits of the rays from each point lo..hi along each of the R shared directions (point-major):
 * prim (-1 for a miss, then u = v = 0), u, v, the ray's tfar, and back[i] = 1 where the hit is on the back
 * of its triangle (n.d > 0 in float64 with the unit face normals normals[3p..]). */
void prtkit_point_hits(intersect1_fn intersect1, void *scene, const float *points, const float *dirs, int64_t lo,
                       int64_t hi, int64_t R, float tfar, const double *normals, int32_t *prim, float *u, float *v,
                       float *tout, uint8_t *back) {
  RayHit h;
  for (int64_t w = lo; w < hi; w++) {
    const float *o = points + 3 * w;
    for (int64_t k = 0; k < R; k++) {
      const int64_t i = (w - lo) * R + k;
      const float *d = dirs + 3 * k;
      set_ray(&h.ray, o[0], o[1], o[2], d[0], d[1], d[2], tfar);
      h.prim_id = h.geom_id = h.inst_id = INVALID;
      intersect1(scene, &h, 0);
      if (h.geom_id == INVALID) {
        prim[i] = -1; u[i] = 0.0f; v[i] = 0.0f; back[i] = 0;
      } else {
        const double *n = normals + 3 * (int64_t)h.prim_id;
        prim[i] = (int32_t)h.prim_id; u[i] = h.u; v[i] = h.v;
        back[i] = ((n[0] * (double)d[0] + n[1] * (double)d[1]) + n[2] * (double)d[2]) > 0.0;
      }
      tout[i] = h.ray.tfar;
    }
  }
}

/* The glossy wavelet bake's strata rays (prtkit.transfer.wavelet_kernels._glossy_rays, operation for
 * operation), each cast as it is made.  Vertex v's stratum s = (face M + row) M + column of the M x M grid on
 * each cube face is jittered by a hash of (s0, v, s); its direction g / |g| (float64) is kept when it lies
 * above the tangent plane (lz > 0 in the frame frames[9v..], row major, float64): loc_out[3c..] its local
 * direction, index_out[c] = (v - lo) 6 M^2 + s, occluded_out[c] = 1 where a triangle lies along the float32
 * ray from origins[3v..] within tfar.  bounds: _SURELY_BELOW, _ROW_BELOW, _ROW_HALF, _FACE_HALF.  Returns
 * how many strata were kept. */
static inline void face_vector(int f, double a, double b, double *x, double *y, double *z) {
  switch (f) {
    case 0: *x = -1.0; *y = -b; *z = -a; break;
    case 1: *x = 1.0; *y = -b; *z = a; break;
    case 2: *x = -a; *y = 1.0; *z = b; break;
    case 3: *x = -a; *y = -1.0; *z = -b; break;
    case 4: *x = -a; *y = -b; *z = 1.0; break;
    default: *x = a; *y = -b; *z = -1.0; break;
  }
}

int64_t prtkit_glossy_strata(occluded1_fn occluded1, void *scene, uint64_t s0, int64_t lo, int64_t hi, int64_t m,
                             const double *centres, const double *frames, const float *origins, float tfar,
                             const double *bounds, double *loc_out, int64_t *index_out, uint8_t *occluded_out) {
  const uint64_t VERTEX = 0xD1B54A32D192ED03ull, MIX2 = 0x94D049BB133111EBull, SALT = 0x57415647ull,
                 MIX1 = 0xBF58476D1CE4E5B9ull;
  const double UNIT = 1.0 / 9007199254740992.0; /* 2**-53 */
  const double surely_below = bounds[0], row_below = bounds[1], row_half = bounds[2], face_half = bounds[3];
  const int64_t per = 6 * m * m;
  const double scale = 2.0 / (double)m;
  int64_t count = 0;
  Ray r;
  for (int64_t v = lo; v < hi; v++) {
    const uint64_t z0 = s0 + (uint64_t)v * VERTEX;
    const double *fr = frames + 9 * v;
    const double f00 = fr[0], f01 = fr[1], f02 = fr[2], f10 = fr[3], f11 = fr[4], f12 = fr[5];
    const double f20 = fr[6], f21 = fr[7], f22 = fr[8];
    for (int f = 0; f < 6; f++) {
      double x0, y0, w0, xa, ya, za, xb, yb, zb;
      face_vector(f, 0.0, 0.0, &x0, &y0, &w0);
      face_vector(f, 1.0, 0.0, &xa, &ya, &za);
      face_vector(f, 0.0, 1.0, &xb, &yb, &zb);
      const double c0 = (f20 * x0 + f21 * y0) + f22 * w0;
      const double ca = fabs(((f20 * xa + f21 * ya) + f22 * za) - c0);
      const double cb = ((f20 * xb + f21 * yb) + f22 * zb) - c0;
      for (int64_t i = 0; i < m; i++) {
        if (c0 + cb * centres[i] + fabs(cb) * row_half * scale + ca * face_half < row_below) continue;
        for (int64_t j = 0; j < m; j++) {
          const int64_t s = ((int64_t)f * m + i) * m + j;
          double ab[2];
          for (int h = 0; h < 2; h++) {
            uint64_t z = (z0 + (uint64_t)(s + h * per) * MIX2) + SALT;
            z = (z ^ (z >> 30)) * MIX1;
            z = (z ^ (z >> 27)) * MIX2;
            z = z ^ (z >> 31);
            const double jit = ((double)(int64_t)(z >> 11) * UNIT - 0.5) * scale;
            ab[h] = (h == 0 ? centres[j] : centres[i]) + jit;
          }
          double x, y, z;
          face_vector(f, ab[0], ab[1], &x, &y, &z);
          if ((f20 * x + f21 * y) + f22 * z < surely_below) continue;
          const double norm = sqrt((x * x + y * y) + z * z);
          x = x / norm; y = y / norm; z = z / norm;
          const double lz = (f20 * x + f21 * y) + f22 * z;
          if (lz > 0) {
            loc_out[3 * count] = (f00 * x + f01 * y) + f02 * z;
            loc_out[3 * count + 1] = (f10 * x + f11 * y) + f12 * z;
            loc_out[3 * count + 2] = lz;
            index_out[count] = (v - lo) * per + s;
            const float *o = origins + 3 * v;
            set_ray(&r, o[0], o[1], o[2], (float)x, (float)y, (float)z, tfar);
            occluded1(scene, &r, 0);
            occluded_out[count] = r.tfar < 0.0f;
            count++;
          }
        }
      }
    }
  }
  return count;
}
