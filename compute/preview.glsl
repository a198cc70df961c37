// Preview renders: camera rays, the objects (sphere, torus, plane from surface.glsl, the Utah
// teapot's Bezier patches), their surface frames for bump mapping, and the dielectric Fresnel
// equations. World frame: the GL cube frame, +y up. docs/CONVENTIONS.md has every formula.
//
// Both passes (preview_geometry.comp, preview_shade.comp) bind the scene at 0 and the teapot at 1.
#ifndef KILN_PREVIEW_GLSL
#define KILN_PREVIEW_GLSL
#include "preview_shared.h"
#include "surface.glsl"

layout(std140, binding = 0) uniform Scene { PreviewParams scene; };

// Control points (xyz) of the 32 patches, then boxes (lo, hi): each patch's, each of its four
// quarters' (4 x 4 cells each), each cell's (quarter by quarter, row by row within one).
layout(std430, binding = 1) readonly buffer Teapot {
  vec4 teapot_control[TEAPOT_PATCHES * 16];
  vec4 teapot_patch_box[TEAPOT_PATCHES * 2];
  vec4 teapot_quarter_box[TEAPOT_PATCHES * 4 * 2];
  vec4 teapot_cell_box[TEAPOT_PATCHES * TEAPOT_CELLS * TEAPOT_CELLS * 2];
};

// The ray through sample grid point ndc in [-1, 1]^2 (x right, y up).
void camera_ray(vec2 ndc, out vec3 o, out vec3 d) {
  if (scene.eye.w == 0.0) {
    o = scene.eye.xyz;
    d = normalize(scene.forward.xyz + ndc.x * scene.right.xyz + ndc.y * scene.up.xyz);
  } else {
    o = scene.eye.xyz + ndc.x * scene.right.xyz + ndc.y * scene.up.xyz;
    d = scene.forward.xyz;
  }
}

// Where a point projects on the grid, as ndc (the inverse of camera_ray).
vec2 camera_ndc(vec3 p) {
  vec3 q = p - scene.eye.xyz;
  vec3 r = scene.right.xyz, u = scene.up.xyz;
  vec2 plane = vec2(dot(q, r) / dot(r, r), dot(q, u) / dot(u, u));
  return scene.eye.w == 0.0 ? plane / max(dot(q, scene.forward.xyz), 1e-20) : plane;
}

vec2 sample_ndc(ivec2 q) {
  return vec2(2.0 * (float(q.x) + 0.5) / float(scene.grid.x) - 1.0, 1.0 - 2.0 * (float(q.y) + 0.5) / float(scene.grid.y));
}



const float MISS = -1.0;

// The analytic surfaces are z-up (surface.glsl); they stand in the world with their z along +y.
vec3 world_from_local(vec3 v) { return vec3(v.x, v.z, -v.y); }
vec3 local_from_world(vec3 v) { return vec3(v.x, -v.z, v.y); }

// A ray's crossing of the surface: distance t along the unit direction, the outward normal, the
// surface parameters and, for the teapot, the patch.
struct Hit {
  float t;
  vec3 n;
  vec2 uv;
  int patch_index;
};

Hit no_hit() { return Hit(MISS, vec3(0.0), vec2(0.0), 0); }

// Entry and exit distances of the ray through an axis-aligned box; empty when t1 < t0.
vec2 ray_box(vec3 o, vec3 inv_d, vec3 lo, vec3 hi) {
  vec3 a = (lo - o) * inv_d, b = (hi - o) * inv_d;
  vec3 near = min(a, b), far = max(a, b);
  return vec2(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}

// surface.glsl's sphere parameters of unit normal n. The colatitude by atan, not acos: acos near
// the poles loses digits (float's 1 - 6e-8 is 3e-4 radians from the pole).
vec2 sphere_uv(vec3 n) {
  vec3 l = local_from_world(n);
  return vec2(fract(atan(-l.y, l.x) / (2.0 * PI)), atan(length(l.xy), l.z) / PI);
}

// ---- Sphere of radius a about the origin: the nearest and farthest crossings.
void intersect_sphere(vec3 o, vec3 d, float a, float t_min, inout Hit front, inout Hit back) {
  float b = dot(o, d);
  vec3 closest = o - b * d;  // the ray's point nearest the centre: no cancellation for far cameras
  float h = a * a - dot(closest, closest);
  if (h < 0.0) return;
  float s = sqrt(h);
  float t0 = -b - s, t1 = -b + s;
  if (t1 <= t_min) return;
  float t = t0 > t_min ? t0 : t1;
  vec3 n = normalize(o + t * d), nb = normalize(o + t1 * d);
  front = Hit(t, n, sphere_uv(n), 0);
  back = Hit(t1, nb, sphere_uv(nb), 0);
}

// ---- Torus about the (world) y axis, major radius a, tube radius b: sphere tracing of its exact
// distance function, finished by Newton steps on it.
float torus_distance(vec3 p, float a, float b) {
  vec3 l = local_from_world(p);
  return length(vec2(length(l.xy) - a, l.z)) - b;
}

vec3 torus_normal(vec3 p, float a) {
  vec3 l = local_from_world(p);
  float r = length(l.xy);
  vec2 radial = r > 0.0 ? l.xy / r : vec2(1.0, 0.0);
  return normalize(world_from_local(l - vec3(radial * a, 0.0)));
}

vec2 torus_uv(vec3 p, float a) {
  vec3 l = local_from_world(p);
  float u = fract(atan(-l.y, l.x) / (2.0 * PI));
  float v = fract(atan(-l.z, length(l.xy) - a) / (2.0 * PI));
  return vec2(u, v);
}

// The first crossing from t0 towards t1 (t1 < t0 marches backwards); MISS if none.
float march_torus(vec3 o, vec3 d, float t0, float t1, float a, float b) {
  float dir = t1 >= t0 ? 1.0 : -1.0;
  float eps = 1e-6 * (a + b);
  float t = t0;
  for (int i = 0; i < 256; ++i) {
    float s = abs(torus_distance(o + t * d, a, b));
    if (s < 4.0 * eps) break;
    t += dir * s;
    if ((t - t1) * dir > 0.0) return MISS;
  }
  for (int i = 0; i < 3; ++i) {  // Newton on the distance along the ray
    vec3 p = o + t * d;
    float slope = dot(torus_normal(p, a), d);
    if (abs(slope) < 1e-4) break;
    t -= torus_distance(p, a, b) / slope;
  }
  return abs(torus_distance(o + t * d, a, b)) < 64.0 * eps ? t : MISS;
}

void intersect_torus(vec3 o, vec3 d, float a, float b, float t_min, inout Hit front, inout Hit back) {
  float r = a + b, c = dot(o, d);
  vec3 closest = o - c * d;
  float h = r * r - dot(closest, closest);
  if (h < 0.0) return;
  float s = sqrt(h);
  float enter = max(-c - s, t_min), leave = -c + s;
  if (leave <= enter) return;
  float tf = march_torus(o, d, enter, leave, a, b);
  if (tf == MISS) return;
  float tb = march_torus(o, d, leave, enter, a, b);
  if (tb == MISS) tb = tf;
  vec3 pf = o + tf * d, pb = o + tb * d;
  front = Hit(tf, torus_normal(pf, a), torus_uv(pf, a), 0);
  back = Hit(tb, torus_normal(pb, a), torus_uv(pb, a), 0);
}

// ---- Plane: surface.glsl's tile of a x b, lying in y = 0, facing +y. Thin: its back is its front.
void intersect_plane(vec3 o, vec3 d, float a, float b, float t_min, inout Hit front, inout Hit back) {
  if (d.y == 0.0) return;
  float t = -o.y / d.y;
  if (t <= t_min) return;
  vec3 l = local_from_world(o + t * d);
  vec2 uv = vec2(l.x / a + 0.5, l.y / b + 0.5);
  if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) return;
  front = Hit(t, vec3(0.0, 1.0, 0.0), uv, 0);
  back = front;
}

// ---- Bicubic Bezier patches: p(u, v) = sum_ij B_j(u) B_i(v) P[4i + j].

void bernstein(float t, out vec4 b, out vec4 db, out vec4 ddb) {
  float s = 1.0 - t;
  b = vec4(s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t);
  db = vec4(-3.0 * s * s, 3.0 * s * (s - 2.0 * t), 3.0 * t * (2.0 * s - t), 3.0 * t * t);
  ddb = vec4(6.0 * s, 6.0 * (3.0 * t - 2.0), 6.0 * (1.0 - 3.0 * t), 6.0 * t);
}

struct PatchPoint {
  vec3 p, pu, pv, puu, puv, pvv;
};

// `second`: also the second derivatives (for n_u, n_v); Newton's steps need none, and a constant
// false lets the compiler drop them.
PatchPoint patch_point(int patch_index, vec2 uv, bool second) {
  vec4 bu, dbu, ddbu, bv, dbv, ddbv;
  bernstein(uv.x, bu, dbu, ddbu);
  bernstein(uv.y, bv, dbv, ddbv);
  PatchPoint s = PatchPoint(vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0));
  for (int i = 0; i < 4; ++i) {
    vec3 row = vec3(0.0), row_u = vec3(0.0), row_uu = vec3(0.0);
    for (int j = 0; j < 4; ++j) {
      vec3 c = teapot_control[patch_index * 16 + 4 * i + j].xyz;
      row += bu[j] * c;
      row_u += dbu[j] * c;
      if (second) row_uu += ddbu[j] * c;
    }
    s.p += bv[i] * row;
    s.pu += bv[i] * row_u;
    s.pv += dbv[i] * row;
    if (second) {
      s.puu += bv[i] * row_uu;
      s.puv += dbv[i] * row_u;
      s.pvv += ddbv[i] * row;
    }
  }
  return s;
}

// The unit normal p_u x p_v; at a patch's collapsed edge (the lid's knob, the base's centre) that
// is zero, and the normal is the limit from inside the patch.
vec3 patch_normal(int patch_index, vec2 uv) {
  PatchPoint s = patch_point(patch_index, uv, false);
  vec3 n = cross(s.pu, s.pv);
  if (dot(n, n) > 1e-12) return normalize(n);
  vec2 inside = uv + 1e-3 * sign(vec2(0.5) - uv);
  s = patch_point(patch_index, inside, false);
  return normalize(cross(s.pu, s.pv));
}

// Newton's method on the ray as two planes (n1 . p = d1, n2 . p = d2), from a cell's centre.
bool newton_patch(int patch_index, vec2 uv0, vec2 cell, vec3 o, vec3 d, vec3 n1, vec3 n2, float t_min,
                  out vec2 uv, out float t) {
  float d1 = dot(n1, o), d2 = dot(n2, o);
  uv = uv0;
  t = MISS;
  for (int i = 0; i < 8; ++i) {
    PatchPoint s = patch_point(patch_index, uv, false);
    vec2 f = vec2(dot(n1, s.p) - d1, dot(n2, s.p) - d2);
    if (max(abs(f.x), abs(f.y)) < 1e-5) {
      vec2 lo = uv0 - 0.55 * cell, hi = uv0 + 0.55 * cell;  // this cell's crossing (neighbours find theirs)
      if (any(lessThan(uv, max(lo, vec2(0.0)))) || any(greaterThan(uv, min(hi, vec2(1.0))))) return false;
      t = dot(s.p - o, d);
      return t > t_min;
    }
    float a = dot(n1, s.pu), b = dot(n1, s.pv), c = dot(n2, s.pu), e = dot(n2, s.pv);
    float det = a * e - b * c;
    if (abs(det) < 1e-12) return false;
    uv -= vec2(e * f.x - b * f.y, a * f.y - c * f.x) / det;
    if (any(lessThan(uv, vec2(-0.5))) || any(greaterThan(uv, vec2(1.5)))) return false;
  }
  return false;
}

void intersect_teapot(vec3 o, vec3 d, float t_min, bool need_back, inout Hit front, inout Hit back) {
  vec3 inv_d = 1.0 / d;
  vec3 n1 = abs(d.x) > abs(d.y) && abs(d.x) > abs(d.z) ? vec3(d.y, -d.x, 0.0) : vec3(0.0, d.z, -d.y);
  n1 = normalize(n1);
  vec3 n2 = cross(n1, d);
  const float cell = 1.0 / float(TEAPOT_CELLS);
  for (int pi = 0; pi < TEAPOT_PATCHES; ++pi) {
    vec2 span = ray_box(o, inv_d, teapot_patch_box[2 * pi].xyz, teapot_patch_box[2 * pi + 1].xyz);
    if (span.y < max(span.x, t_min)) continue;
    if (!need_back && front.t != MISS && span.x > front.t) continue;
    for (int q = 0; q < 4; ++q) {
      int qbox = 2 * (pi * 4 + q);
      vec2 qs = ray_box(o, inv_d, teapot_quarter_box[qbox].xyz, teapot_quarter_box[qbox + 1].xyz);
      if (qs.y < max(qs.x, t_min)) continue;
      if (!need_back && front.t != MISS && qs.x > front.t) continue;
    for (int c = 0; c < 16; ++c) {
      int box = 2 * (pi * TEAPOT_CELLS * TEAPOT_CELLS + q * 16 + c);
      vec2 cs = ray_box(o, inv_d, teapot_cell_box[box].xyz, teapot_cell_box[box + 1].xyz);
      if (cs.y < max(cs.x, t_min)) continue;
      if (!need_back && front.t != MISS && cs.x > front.t) continue;
      ivec2 at = ivec2(q & 1, q >> 1) * 4 + ivec2(c & 3, c >> 2);  // the cell in the patch
      vec2 uv0 = (vec2(at) + 0.5) * cell;
      vec2 uv;
      float t;
      if (!newton_patch(pi, uv0, vec2(cell), o, d, n1, n2, t_min, uv, t)) continue;
      if (front.t == MISS || t < front.t) front = Hit(t, vec3(0.0), uv, pi);
      if (back.t == MISS || t > back.t) back = Hit(t, vec3(0.0), uv, pi);
    }
    }
  }
  if (front.t != MISS) front.n = patch_normal(front.patch_index, front.uv);
  if (back.t != MISS) back.n = patch_normal(back.patch_index, back.uv);
}

// The nearest crossing past t_min and the farthest one (the view ray's way out of the object).
void intersect_object(int object, vec3 o, vec3 d, vec4 shape, float t_min, bool need_back, out Hit front,
                      out Hit back) {
  front = no_hit();
  back = no_hit();
  if (object == OBJECT_SPHERE) intersect_sphere(o, d, shape.x, t_min, front, back);
  else if (object == OBJECT_TORUS) intersect_torus(o, d, shape.x, shape.y, t_min, front, back);
  else if (object == OBJECT_PLANE) intersect_plane(o, d, shape.x, shape.y, t_min, front, back);
  else intersect_teapot(o, d, t_min, need_back, front, back);
}

// ---- Surface frames for bump mapping: position, tangents per unit (u, v), the unit outward normal
// and its derivatives n_u, n_v (the D n_u, D n_v terms of the exact normal, docs/CONVENTIONS.md).
struct Frame {
  vec3 p, pu, pv, n, nu, nv;
};

Frame object_frame(int object, vec4 shape, int patch_index, vec2 uv) {
  Frame f;
  if (object == OBJECT_TEAPOT) {
    PatchPoint s = patch_point(patch_index, uv, true);
    vec3 m = cross(s.pu, s.pv);
    float len = length(m);
    f.p = s.p;
    f.pu = s.pu;
    f.pv = s.pv;
    f.n = patch_normal(patch_index, uv);
    // n = m / |m|: n_u = (m_u - n (n . m_u)) / |m|, m_u = p_uu x p_v + p_u x p_uv.
    vec3 mu = cross(s.puu, s.pv) + cross(s.pu, s.puv), mv = cross(s.puv, s.pv) + cross(s.pu, s.pvv);
    f.nu = len > 1e-6 ? (mu - f.n * dot(f.n, mu)) / len : vec3(0.0);
    f.nv = len > 1e-6 ? (mv - f.n * dot(f.n, mv)) / len : vec3(0.0);
    return f;
  }
  int kind = object == OBJECT_SPHERE ? SURFACE_SPHERE : object == OBJECT_TORUS ? SURFACE_TORUS : SURFACE_PLANE;
  SurfacePoint s = surface_point(kind, uv.x, uv.y, shape.x, shape.y);
  f.p = world_from_local(s.p);
  f.pu = world_from_local(s.pu);
  f.pv = world_from_local(s.pv);
  f.n = world_from_local(s.n);
  f.nu = s.ku * f.pu;  // lines of curvature: n_u = k_u p_u
  f.nv = s.kv * f.pv;
  return f;
}

// Blinn's bump through the surface gradient: n' = n - (D_u (p_v x n) + D_v (n x p_u)) / (n . (p_u x p_v)).
vec3 blinn_normal(Frame f, vec3 dd) {
  float jacobian = dot(f.n, cross(f.pu, f.pv));
  if (abs(jacobian) < 1e-12) return f.n;  // a pole: no tangent frame, no bump
  return normalize(f.n - (dd.y * cross(f.pv, f.n) + dd.z * cross(f.n, f.pu)) / jacobian);
}

// The displaced surface's normal: (p_u + D_u n + D n_u) x (p_v + D_v n + D n_v), normalised.
vec3 exact_normal(Frame f, vec3 dd) {
  vec3 m = cross(f.pu + dd.y * f.n + dd.x * f.nu, f.pv + dd.z * f.n + dd.x * f.nv);
  float len = length(m);
  return len > 1e-12 ? m / len : f.n;
}

// ---- Fresnel reflectance of unpolarised light from index n1 into n2 at incidence cos_i in [0, 1].

float fresnel_exact(float cos_i, float n1, float n2) {
  float eta = n1 / n2;
  float sin2_t = eta * eta * max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t >= 1.0) return 1.0;  // total internal reflection
  float cos_t = sqrt(1.0 - sin2_t);
  float rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  float rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

// Schlick's approximation, on the angle in the rarer medium (so it also knows total reflection).
float fresnel_schlick(float cos_i, float n1, float n2) {
  float r0 = (n1 - n2) / (n1 + n2);
  r0 *= r0;
  float c = cos_i;
  if (n1 > n2) {
    float eta = n1 / n2;
    float sin2_t = eta * eta * max(0.0, 1.0 - cos_i * cos_i);
    if (sin2_t >= 1.0) return 1.0;
    c = sqrt(1.0 - sin2_t);
  }
  float m = 1.0 - c;
  return r0 + (1.0 - r0) * m * m * m * m * m;
}

#endif
