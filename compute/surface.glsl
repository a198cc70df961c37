// The parametric surfaces of bump maps (docs/CONVENTIONS.md, Surfaces): position, tangents and principal
// curvatures at (u, v), for plane, sphere, cylinder and torus. Each is a lines-of-curvature
// parametrisation oriented so that n = (p_u x p_v) / |p_u x p_v| points outwards, with
// curvature k > 0 where n bends towards the tangent (n_u = k_u p_u, n_v = k_v p_v).
#ifndef KILN_SURFACE_GLSL
#define KILN_SURFACE_GLSL
#include "bump_shared.h"

const float PI = 3.14159265358979323846;

struct SurfacePoint {
  vec3 p, pu, pv, n;  // position, dp/du, dp/dv (per unit texture coordinate), unit normal
  float ku, kv;       // principal curvatures along u and v (1 / world units)
};

// a, b: plane tile size (L_u, L_v); sphere radius; cylinder radius and length; torus major and
// minor radius.
SurfacePoint surface_point(int kind, float u, float v, float a, float b) {
  SurfacePoint s;
  if (kind == SURFACE_PLANE) {  // plane z = 0: x along +u, y along +v (down the rows), normal +z
    s.p = vec3(a * (u - 0.5), b * (v - 0.5), 0.0);
    s.pu = vec3(a, 0.0, 0.0);
    s.pv = vec3(0.0, b, 0.0);
    s.n = vec3(0.0, 0.0, 1.0);
    s.ku = s.kv = 0.0;
  } else if (kind == SURFACE_SPHERE) {  // sphere: longitude 2 pi u from +x, colatitude pi v from the +z pole
    float phi = 2.0 * PI * u, theta = PI * v;
    float st = sin(theta), ct = cos(theta), sp = sin(phi), cp = cos(phi);
    s.n = vec3(st * cp, -st * sp, ct);
    s.p = a * s.n;
    s.pu = 2.0 * PI * a * vec3(-st * sp, -st * cp, 0.0);
    s.pv = PI * a * vec3(ct * cp, -ct * sp, -st);
    s.ku = s.kv = 1.0 / a;
  } else if (kind == SURFACE_CYLINDER) {  // cylinder about z: angle 2 pi u, z from +length/2 (top row) down
    float phi = 2.0 * PI * u, sp = sin(phi), cp = cos(phi);
    s.n = vec3(cp, -sp, 0.0);
    s.p = vec3(a * cp, -a * sp, b * (0.5 - v));
    s.pu = 2.0 * PI * a * vec3(-sp, -cp, 0.0);
    s.pv = vec3(0.0, 0.0, -b);
    s.ku = 1.0 / a;
    s.kv = 0.0;
  } else {  // torus about z: angle 2 pi u around the axis, 2 pi v around the tube
    float phi = 2.0 * PI * u, psi = 2.0 * PI * v;
    float sp = sin(phi), cp = cos(phi), ss = sin(psi), cs = cos(psi);
    float c = a + b * cs;
    s.n = vec3(cs * cp, -cs * sp, -ss);
    s.p = vec3(c * cp, -c * sp, -b * ss);
    s.pu = 2.0 * PI * c * vec3(-sp, -cp, 0.0);
    s.pv = 2.0 * PI * b * vec3(-ss * cp, ss * sp, -cs);
    s.ku = cs / c;
    s.kv = 1.0 / b;
  }
  return s;
}

#endif
