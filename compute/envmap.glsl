// Environment-map parametrisations, all in the GL cube frame (+y up; the panorama's centre
// column looks down +z). docs/CONVENTIONS.md (Environment maps) draws each one.
//
// Pixel coordinates are continuous, in texels, with texel (i, j) covering [i, i+1) x [j, j+1),
// so its centre is (i + 0.5, j + 0.5). OpenEXR's maps put their samples on integer pixel
// positions instead ("edge-aligned"); its functions take and return those positions.
//
// The includer defines `vec4 env_texel(ivec2 pixel)`, the stored value of one texel of the
// input map (its pixel lies inside the image), before calling the samplers.
#ifndef KILN_ENVMAP_GLSL
#define KILN_ENVMAP_GLSL
#include "envmap_shared.h"

const float ENV_PI = 3.14159265358979;
const float ENV_INV_PI = 0.318309886183791;
const float ENV_INV_2PI = 0.159154943091895;

vec4 env_texel(ivec2 pixel);

// OpenEXR's frame is the GL frame mirrored in x: the same panorama then looks the same in both.
vec3 openexr_from_gl(vec3 d) { return vec3(-d.x, d.y, d.z); }

// ---- Lat-long (gl): u = atan2(x, z) / 2pi + 1/2 rightwards, theta = acos(y) down the rows.

vec3 latlong_direction(vec2 q, vec2 size, out float solid_angle) {
  float phi = 2.0 * ENV_PI * (q.x / size.x - 0.5);
  float theta = ENV_PI * q.y / size.y;
  solid_angle = abs(sin(theta));
  return vec3(sin(theta) * sin(phi), cos(theta), sin(theta) * cos(phi));
}

// atan(x, z) where x = z = 0 (the poles) is undefined in GLSL: any longitude is right there.
float longitude(vec3 d) { return atan(d.x, (d.x == 0.0 && d.z == 0.0) ? 1.0 : d.z); }

// Bilinear, with longitude wrapping and a neighbour across a pole half a turn away.
vec4 latlong_texel(int x, int y, ivec2 size) {
  if (y < 0) {
    y = -1 - y;
    x += size.x / 2;
  } else if (y >= size.y) {
    y = 2 * size.y - 1 - y;
    x += size.x / 2;
  }
  if (x >= size.x) x -= size.x;
  if (x >= size.x) x -= size.x;
  if (x < 0) x += size.x;
  return env_texel(ivec2(x, y));
}

vec4 sample_latlong(vec3 d, ivec2 size) {
  float u = longitude(d) * ENV_INV_2PI + 0.5;
  float v = atan(length(d.xz), d.y) * ENV_INV_PI;
  vec2 f = vec2(u, v) * vec2(size) - 0.5;
  vec2 f0 = floor(f), t = f - f0;
  ivec2 i = ivec2(f0);
  return mix(mix(latlong_texel(i.x, i.y, size), latlong_texel(i.x + 1, i.y, size), t.x),
             mix(latlong_texel(i.x, i.y + 1, size), latlong_texel(i.x + 1, i.y + 1, size), t.x), t.y);
}

// ---- OpenEXR lat-long: latitude pi/2 at pixel row 0, longitude pi at column 0 to -pi at W-1.

vec3 latlong_openexr_direction(vec2 pos, vec2 size, out float solid_angle) {
  float lat = -ENV_PI * (pos.y / (size.y - 1.0) - 0.5);
  float lon = -2.0 * ENV_PI * (pos.x / (size.x - 1.0) - 0.5);
  solid_angle = abs(cos(lat));
  return openexr_from_gl(vec3(sin(lon) * cos(lat), sin(lat), cos(lon) * cos(lat)));
}

// Bilinear between the pixels around `pos`, clamped to `lo`..`hi` as OpenEXR's EnvmapImage::sample.
vec4 bilinear_clamped(vec2 pos, ivec2 lo, ivec2 hi) {
  vec2 f0 = floor(pos), t = pos - f0;
  ivec2 a = clamp(ivec2(f0), lo, hi), b = clamp(ivec2(f0) + 1, lo, hi);
  return mix(mix(env_texel(a), env_texel(ivec2(b.x, a.y)), t.x),
             mix(env_texel(ivec2(a.x, b.y)), env_texel(b), t.x), t.y);
}

vec4 sample_latlong_openexr(vec3 d, ivec2 size) {
  vec3 e = openexr_from_gl(d);
  float lat = atan(e.y, length(e.xz));
  float lon = longitude(e);
  vec2 pos = vec2(lon / (-2.0 * ENV_PI) + 0.5, lat / -ENV_PI + 0.5) * vec2(size - 1);
  return bilinear_clamped(pos, ivec2(0), size - 1);
}

// ---- GL cube faces: +X -X +Y -Y +Z -Z, sc and tc by the face table, t down the rows.

// The direction through face coordinates (sc, tc) in [-1, 1]^2 (beyond it: the face's plane).
vec3 cube_direction(int face, vec2 c) {
  switch (face) { KILN_CUBE_FACE_DIRECTIONS(vec3, c.x, c.y); }
}

// The face a direction hits, and (s, t) in [0, 1]^2 on it.
int cube_face(vec3 d, out vec2 st) {
  vec3 a = abs(d);
  int face;
  float sc, tc, ma;
  if (a.x >= a.y && a.x >= a.z) {
    face = d.x > 0.0 ? 0 : 1;
    ma = a.x;
    sc = d.x > 0.0 ? -d.z : d.z;
    tc = -d.y;
  } else if (a.y >= a.z) {
    face = d.y > 0.0 ? 2 : 3;
    ma = a.y;
    sc = d.x;
    tc = d.y > 0.0 ? d.z : -d.z;
  } else {
    face = d.z > 0.0 ? 4 : 5;
    ma = a.z;
    sc = d.z > 0.0 ? d.x : -d.x;
    tc = -d.y;
  }
  ma = max(ma, 1e-30);  // d = 0 is no direction; any face will do
  st = (vec2(sc, tc) / ma + 1.0) * 0.5;
  return face;
}

// Solid angle per unit of (sc, tc) area, up to a constant: 1 / (1 + sc^2 + tc^2)^(3/2).
float cube_solid_angle(vec2 c) {
  float r2 = 1.0 + dot(c, c);
  return inversesqrt(r2 * r2 * r2);
}

// A layout places each face's N x N square at (x, y) of the image, rotated half a turn where
// `rotated` is 1: faces[f] = (x, y, rotated, present).
ivec2 layout_pixel(ivec4 place, ivec2 texel, int n) {
  if (place.z != 0) texel = ivec2(n - 1) - texel;
  return place.xy + texel;
}

// Texel (i, j) of `face`, where i or j may lie one texel beyond the face, moved to the texel its
// centre's direction hits on the neighbouring face, so that filtering is continuous over edges.
void cube_wrap(inout int face, inout ivec2 texel, int n) {
  if (any(lessThan(texel, ivec2(0))) || any(greaterThanEqual(texel, ivec2(n)))) {
    vec2 c = (2.0 * vec2(texel) + 1.0) / float(n) - 1.0;
    vec2 st;
    face = cube_face(cube_direction(face, c), st);
    texel = clamp(ivec2(floor(st * float(n))), ivec2(0), ivec2(n - 1));
  }
}

vec4 cube_texel(int face, ivec2 texel, int n, ivec4 faces[6]) {
  cube_wrap(face, texel, n);
  return env_texel(layout_pixel(faces[face], texel, n));
}

vec4 sample_cube(vec3 d, int n, ivec4 faces[6]) {
  vec2 st;
  int face = cube_face(d, st);
  vec2 f = st * float(n) - 0.5;
  vec2 f0 = floor(f), t = f - f0;
  ivec2 i = ivec2(f0);
  return mix(mix(cube_texel(face, i, n, faces), cube_texel(face, i + ivec2(1, 0), n, faces), t.x),
             mix(cube_texel(face, i + ivec2(0, 1), n, faces), cube_texel(face, i + 1, n, faces), t.x), t.y);
}

// ---- OpenEXR cube: faces stacked +X -X +Y -Y +Z -Z down one N x 6N image, each in its own
// orientation (CubeMap::pixelPosition), samples edge-aligned: position 0 and N-1 lie on the edges.

// In-face position (CubeMap's positionInFace) of pixel position `local` within face `face`'s square.
vec2 openexr_in_face(int face, vec2 local, float n1) {
  switch (face) {
    case 0: return vec2(n1 - local.y, local.x);
    case 1: return vec2(n1 - local.y, n1 - local.x);
    case 2: return vec2(local.x, n1 - local.y);
    case 3: return local;
    case 4: return vec2(n1 - local.x, n1 - local.y);
    default: return vec2(local.x, n1 - local.y);
  }
}

// Pixel position within the face's square of in-face position `pif` (inverse of the above).
vec2 openexr_local(int face, vec2 pif, float n1) {
  switch (face) {
    case 0: return vec2(pif.y, n1 - pif.x);
    case 1: return vec2(n1 - pif.y, n1 - pif.x);
    case 2: return vec2(pif.x, n1 - pif.y);
    case 3: return pif;
    case 4: return vec2(n1 - pif.x, n1 - pif.y);
    default: return vec2(pif.x, n1 - pif.y);
  }
}

vec3 cube_openexr_direction(int face, vec2 pif, float n1, out float solid_angle) {
  vec2 p = n1 > 0.0 ? pif / n1 * 2.0 - 1.0 : vec2(0.0);
  solid_angle = cube_solid_angle(p);
  vec3 e;
  switch (face) {
    case 0: e = vec3(1.0, p.x, p.y); break;
    case 1: e = vec3(-1.0, p.x, p.y); break;
    case 2: e = vec3(p.x, 1.0, p.y); break;
    case 3: e = vec3(p.x, -1.0, p.y); break;
    case 4: e = vec3(p.x, p.y, 1.0); break;
    default: e = vec3(p.x, p.y, -1.0); break;
  }
  return openexr_from_gl(e);
}

vec4 sample_cube_openexr(vec3 d, int n) {
  vec3 e = openexr_from_gl(d);
  vec3 a = abs(e);
  int face;
  vec2 pif;
  float n1 = float(n - 1);
  if (a.x >= a.y && a.x >= a.z) {
    face = e.x > 0.0 ? 0 : 1;
    pif = (e.yz / max(a.x, 1e-30) + 1.0) * 0.5 * n1;
  } else if (a.y >= a.z) {
    face = e.y > 0.0 ? 2 : 3;
    pif = (e.xz / a.y + 1.0) * 0.5 * n1;
  } else {
    face = e.z > 0.0 ? 4 : 5;
    pif = (e.xy / a.z + 1.0) * 0.5 * n1;
  }
  vec2 pos = openexr_local(face, pif, n1) + vec2(0.0, float(face * n));
  return bilinear_clamped(pos, ivec2(0, face * n), ivec2(n - 1, face * n + n - 1));
}

// ---- Sphere map (GL_SPHERE_MAP), seen from c = +z: s rightwards, t up (row 0 at the top), so the
// image is what a mirror ball at the origin looks like from far along +z.

// The reflected direction at (s, t); false outside the unit disc, where the map holds nothing.
bool sphere_direction(vec2 st, out vec3 d) {
  vec2 xy = 2.0 * st - 1.0;
  float r2 = dot(xy, xy);
  if (r2 > 1.0) return false;
  vec3 n = vec3(xy, sqrt(1.0 - r2));
  d = 2.0 * n.z * n - vec3(0.0, 0.0, 1.0);  // b = 2 (c . n) n - c
  return true;
}

vec4 sample_sphere(vec3 d, ivec2 size) {
  vec3 b = normalize(d);
  float m = 2.0 * sqrt(b.x * b.x + b.y * b.y + (b.z + 1.0) * (b.z + 1.0));
  vec2 st = m > 1e-6 ? b.xy / m + 0.5 : vec2(1.0, 0.5);  // -c itself maps to the whole rim
  vec2 pos = vec2(st.x, 1.0 - st.y) * vec2(size) - 0.5;
  return bilinear_clamped(pos, ivec2(0), size - 1);
}

// ---- Any map: `map` is one of the MAP_ constants; size = (width, height), n = cube face size.
vec4 sample_map(int map, vec3 d, ivec2 size, int n, ivec4 faces[6]) {
  switch (map) {
    case MAP_LATLONG: return sample_latlong(d, size);
    case MAP_LATLONG_OPENEXR: return sample_latlong_openexr(d, size);
    case MAP_CUBE: return sample_cube(d, n, faces);
    case MAP_CUBE_OPENEXR: return sample_cube_openexr(d, n);
    default: return sample_sphere(d, size);
  }
}

#endif
