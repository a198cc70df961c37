#version 450
// Preview, second pass: shades each sample from the first pass's buffer (preview_geometry.comp)
// and the environment map. Mirror: the environment in b = 2 (c . n) n - c. Diffuse: irradiance
// from order-2 spherical harmonics. Glass: reflection and refraction weighted by the Fresnel
// equations, leaving the object through the surface the refracted ray, marched through the
// first pass's depths, crosses (the thickness model in docs/CONVENTIONS.md). PBR (metallic-
// roughness): the split sum from a baked IBL set, or, for the reference, the environment itself
// integrated against the same BRDF by a fixed GGX and cosine sample set.
#extension GL_GOOGLE_include_directive : require
#include "preview.glsl"
#include "envmap.glsl"
#include "ibl.glsl"
#include "ibl_shared.h"

layout(local_size_x = PREVIEW_GROUP_SIZE, local_size_y = PREVIEW_GROUP_SIZE, local_size_z = 1) in;

layout(push_constant) uniform Push { PreviewPush pc; };

layout(constant_id = SHADE_SPEC_OBJECT) const int OBJECT = OBJECT_SPHERE;
layout(constant_id = SHADE_SPEC_MATERIAL) const int MATERIAL = MATERIAL_MIRROR;
layout(constant_id = SHADE_SPEC_ENV_MAP) const int ENV_MAP = MAP_LATLONG;
layout(constant_id = SHADE_SPEC_BUMP) const int BUMP = PREVIEW_BUMP_NONE;
layout(constant_id = SHADE_SPEC_THICKNESS) const int THICKNESS = THICKNESS_RAY;
layout(constant_id = SHADE_SPEC_FRESNEL) const int FRESNEL = FRESNEL_EXACT;
layout(constant_id = SHADE_SPEC_REFINE) const int REFINE = 2;
layout(constant_id = SHADE_SPEC_REFERENCE) const bool REFERENCE = false;
const int MARCH_STEPS = 48;                       // glass: march steps of optics.z along the way in

layout(std430, binding = 2) readonly buffer Front { vec4 front_in[]; };
layout(std430, binding = 3) readonly buffer Back { vec4 back_in[]; };
layout(std430, binding = 4) readonly buffer Surface { vec4 surface_in[]; };
layout(binding = 5) uniform samplerBuffer environment_texels;  // RGBA
layout(binding = 6) uniform samplerBuffer bump_texels;         // D, dD/du, dD/dv, unused
layout(std430, binding = 7) writeonly buffer Colour { vec4 colour_out[]; };  // RGB, coverage
layout(std430, binding = 8) writeonly buffer Aov { vec4 aov_out[]; };        // shading normal, distance
layout(std430, binding = 9) writeonly buffer Aov2 { vec4 aov2_out[]; };      // Fresnel, u, v
layout(binding = 10) uniform samplerBuffer chain_texels;       // pbr: the specular chain's levels stacked (RGB)
layout(binding = 11) uniform samplerBuffer irradiance_texels;  // pbr: E / pi, six faces stacked (RGB)
layout(binding = 12) uniform samplerBuffer brdf_texels;        // pbr: the BRDF table (scale, bias)

vec4 env_texel(ivec2 pixel) { return texelFetch(environment_texels, pixel.y * scene.env_size.x + pixel.x); }

vec3 environment(vec3 w) {
  mat3 turn = transpose(mat3(scene.turn[0].xyz, scene.turn[1].xyz, scene.turn[2].xyz));
  return sample_map(ENV_MAP, turn * w, scene.env_size.xy, scene.env_size.z, scene.env_faces).rgb;
}

// E(n) / pi = sum c_lm Y_lm(n) (Ramamoorthi and Hanrahan 2001), coefficients weighted on the host.
vec3 irradiance(vec3 w) {
  mat3 turn = transpose(mat3(scene.turn[0].xyz, scene.turn[1].xyz, scene.turn[2].xyz));
  vec3 n = turn * w;
  float basis[9] = float[9](KILN_SH_BASIS(n.x, n.y, n.z));
  vec3 e = vec3(0.0);
  for (int i = 0; i < 9; ++i) e += basis[i] * scene.sh[i].rgb;
  return max(e, vec3(0.0));
}

// D, D_u, D_v at (u, v): bilinear, repeating, scaled, per unit of the surface's own (u, v).
vec3 bump_at(vec2 uv) {
  ivec2 size = scene.grid.zw;
  vec2 f = fract(uv * scene.uv_repeat.xy) * vec2(size) - 0.5;
  vec2 f0 = floor(f), t = f - f0;
  ivec2 i0 = ivec2(f0);
  ivec2 a = (i0 + size) % size, b = (i0 + 1 + size) % size;
  vec4 v = mix(mix(texelFetch(bump_texels, a.y * size.x + a.x), texelFetch(bump_texels, a.y * size.x + b.x), t.x),
               mix(texelFetch(bump_texels, b.y * size.x + a.x), texelFetch(bump_texels, b.y * size.x + b.x), t.x), t.y);
  return scene.optics.y * v.xyz * vec3(1.0, scene.uv_repeat.xy);
}

// Where point p lies against the first pass's buffer, at the sample it projects to (`at`): 0
// between that sample's near and far crossings (inside the object as the camera sees it), 1 behind
// the far one, -1 in front of the near one, 2 off the object on screen.
int outside_of(vec3 p, out int at) {
  vec2 ndc = camera_ndc(p);
  ivec2 e = ivec2(floor((vec2(ndc.x, -ndc.y) + 1.0) * 0.5 * vec2(scene.grid.xy)));
  at = 0;
  if (any(lessThan(e, ivec2(0))) || any(greaterThanEqual(e, scene.grid.xy))) return 2;
  at = e.y * scene.grid.x + e.x;
  vec4 near_crossing = front_in[at];
  if (near_crossing.w == MISS) return 2;
  vec3 o2, d2;
  camera_ray(sample_ndc(e), o2, d2);
  float t = dot(p - o2, d2), slack = 0.25 * scene.optics.z;
  if (t > back_in[at].w) return 1;
  if (t < near_crossing.w - slack) return -1;
  return 0;
}

// ---- PBR. The IBL set's cubes are GL faces stacked (N x 6N), a chain's levels one under another
// in an image as wide as level 0 (the ibl baker's result).

vec3 stack_texel(samplerBuffer texels, int width, int row0, int n, int face, ivec2 t) {
  cube_wrap(face, t, n);
  return texelFetch(texels, (row0 + face * n + t.y) * width + t.x).rgb;
}

vec3 stack_bilinear(samplerBuffer texels, int width, int row0, int n, vec3 d) {
  vec2 st;
  int face = cube_face(d, st);
  vec2 f = st * float(n) - 0.5, f0 = floor(f), t = f - f0;
  ivec2 i = ivec2(f0);
  return mix(mix(stack_texel(texels, width, row0, n, face, i), stack_texel(texels, width, row0, n, face, i + ivec2(1, 0)), t.x),
             mix(stack_texel(texels, width, row0, n, face, i + ivec2(0, 1)), stack_texel(texels, width, row0, n, face, i + 1), t.x),
             t.y);
}

// The prefiltered radiance at roughness r: the chain read at level r (mips - 1), between levels
// linearly, as engines read it.
vec3 prefiltered(vec3 d, float r) {
  int size = scene.ibl.x, mips = scene.ibl.y;
  float lod = r * float(mips - 1);
  int m0 = min(int(lod), mips - 1), m1 = min(m0 + 1, mips - 1);
  int row = 0;
  for (int m = 0; m < m0; ++m) row += 6 * max(1, size >> m);
  vec3 a = stack_bilinear(chain_texels, size, row, max(1, size >> m0), d);
  vec3 b = stack_bilinear(chain_texels, size, row + 6 * max(1, size >> m0), max(1, size >> m1), d);
  return mix(a, b, lod - float(m0));
}

vec2 brdf_terms(float nov, float r) {
  int n = scene.ibl.w;
  vec2 f = clamp(vec2(nov, r) * float(n) - 0.5, vec2(0.0), vec2(float(n - 1)));
  ivec2 i = ivec2(floor(f));
  ivec2 j = min(i + 1, ivec2(n - 1));
  vec2 t = f - vec2(i);
  vec2 a = texelFetch(brdf_texels, i.y * n + i.x).xy, b = texelFetch(brdf_texels, i.y * n + j.x).xy;
  vec2 c = texelFetch(brdf_texels, j.y * n + i.x).xy, e = texelFetch(brdf_texels, j.y * n + j.x).xy;
  return mix(mix(a, b, t.x), mix(c, e, t.x), t.y);
}

float radical_inverse(uint bits) {
  bits = (bits << 16u) | (bits >> 16u);
  bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
  bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
  bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
  bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
  return float(bits) * 2.3283064365386963e-10;
}

// f = c_diff / pi + D V F (Schlick's F from F0 to 1), c_diff = base (1 - metallic),
// F0 = mix(0.04, base, metallic), in the world frame (the environment turned as elsewhere).
vec3 pbr_shade(vec3 n, vec3 v) {
  vec3 base = scene.tint.rgb;
  float metallic = scene.pbr.x, r = scene.pbr.y, a2 = r * r * r * r;
  vec3 f0 = mix(vec3(0.04), base, metallic), c_diff = base * (1.0 - metallic);
  float nov = max(dot(n, v), 1e-4);
  if (!REFERENCE) {
    mat3 turn = transpose(mat3(scene.turn[0].xyz, scene.turn[1].xyz, scene.turn[2].xyz));
    vec2 ab = brdf_terms(nov, r);
    vec3 irr = stack_bilinear(irradiance_texels, scene.ibl.z, 0, scene.ibl.z, turn * n);
    return c_diff * irr + prefiltered(turn * reflect(-v, n), r) * (f0 * ab.x + ab.y);
  }
  // The reference: the same integral over the environment, by a fixed set of samples per texel.
  mat3 to_world = frame_about(n);
  int count = int(scene.pbr.z);
  vec3 spec = vec3(0.0), diff = vec3(0.0);
  for (int s = 0; s < count; ++s) {
    float xi = (float(s) + 0.5) / float(count), phi = 2.0 * IBL_PI * radical_inverse(uint(s));
    vec3 h = to_world * ggx_half_vector(xi, phi, a2);
    float voh = dot(v, h);
    vec3 l = 2.0 * voh * h - v;
    float nol = dot(n, l), noh = dot(n, h);
    if (nol > 0.0 && voh > 0.0 && noh > 0.0) {
      float fc = pow(max(1.0 - voh, 0.0), 5.0);  // pow of a negative is undefined: voh may round past 1
      spec += environment(l) * ((f0 + (1.0 - f0) * fc) * (4.0 * smith_visibility(nov, nol, a2) * nol * voh / noh));
    }
    // Cosine-weighted: l = (sqrt(xi) cos phi, sqrt(xi) sin phi, sqrt(1 - xi)), pdf = NoL / pi.
    vec3 c = to_world * vec3(sqrt(xi) * cos(phi), sqrt(xi) * sin(phi), sqrt(1.0 - xi));
    diff += environment(c);
  }
  return (c_diff * diff + spec) / float(count);
}

float fresnel(float cos_i, float n1, float n2) {
  return FRESNEL == FRESNEL_EXACT ? fresnel_exact(cos_i, n1, n2) : fresnel_schlick(cos_i, n1, n2);
}

void main() {
  ivec2 q = ivec2(gl_GlobalInvocationID.x, int(gl_GlobalInvocationID.y) + pc.row0);
  if (q.x >= scene.grid.x || q.y >= scene.grid.y) return;
  int k = q.y * scene.grid.x + q.x;
  vec3 o, d;
  camera_ray(sample_ndc(q), o, d);
  vec4 front = front_in[k];
  if (front.w == MISS) {
    colour_out[k] = vec4(scene.background.w > 0.0 ? scene.background.rgb : environment(d), 0.0);
    aov_out[k] = vec4(0.0);
    aov2_out[k] = vec4(0.0);
    return;
  }
  vec4 surface = surface_in[k];
  vec3 n = front.xyz;
  if (BUMP != PREVIEW_BUMP_NONE) {
    Frame f = object_frame(OBJECT, scene.shape, int(surface.z), surface.xy);
    vec3 dd = bump_at(surface.xy);
    n = BUMP == PREVIEW_BUMP_BLINN ? blinn_normal(f, dd) : exact_normal(f, dd);
  }
  bool entering = dot(d, front.xyz) < 0.0;
  vec3 facing = entering ? n : -n;  // towards the viewer
  float ior = scene.optics.x, reflectance = 0.0;
  vec3 colour;
  if (MATERIAL == MATERIAL_MIRROR) {
    colour = scene.tint.rgb * environment(reflect(d, facing));
  } else if (MATERIAL == MATERIAL_DIFFUSE) {
    colour = scene.tint.rgb * irradiance(facing);
  } else if (MATERIAL == MATERIAL_PBR) {
    colour = pbr_shade(facing, -d);
  } else {
    float cos1 = min(1.0, abs(dot(d, facing)));
    vec3 mirrored = environment(reflect(d, facing));
    if (!entering) {  // the eye is inside: the way out is this crossing
      reflectance = fresnel(cos1, ior, 1.0);
      vec3 out_dir = refract(d, facing, ior);
      vec3 transmitted = reflectance < 1.0 ? environment(out_dir) : vec3(0.0);
      colour = reflectance * mirrored + (1.0 - reflectance) * scene.tint.rgb * transmitted;
    } else if (THICKNESS == THICKNESS_THIN) {  // thin shell: both faces at one angle, inter-reflections summed
      reflectance = fresnel(cos1, 1.0, ior);
      float slab = 2.0 * reflectance / (1.0 + reflectance);
      colour = slab * mirrored + (1.0 - slab) * scene.tint.rgb * environment(d);
    } else {
      reflectance = fresnel(cos1, 1.0, ior);
      vec3 inside = refract(d, facing, 1.0 / ior);
      // The way out, from the first pass's buffer alone: march along the refracted ray until it
      // leaves the span between the near and far crossings seen where it lies on screen, halve
      // the last step 6 times, then REFINE steps to the tangent plane of the far surface there.
      vec3 entry = o + d * front.w;
      vec3 exit_normal = back_in[k].xyz;
      vec3 lo = entry, hi = entry;
      int state = 1, at = k;
      for (int i = 1; i <= MARCH_STEPS; ++i) {
        hi = entry + inside * (scene.optics.z * float(i));
        state = outside_of(hi, at);
        if (state != 0) break;
        lo = hi;
      }
      int hi_at = at;
      for (int i = 0; i < 6 && state != 0; ++i) {
        vec3 mid = 0.5 * (lo + hi);
        int mid_at;
        int s = outside_of(mid, mid_at);
        if (s == 0) {
          lo = mid;
        } else {
          hi = mid;
          state = s;
          hi_at = mid_at;
        }
      }
      if (state == 1) exit_normal = back_in[hi_at].xyz;         // out through the far surface
      else if (state == -1) exit_normal = front_in[hi_at].xyz;  // back out through the near one
      for (int i = 0; i < REFINE && state == 1; ++i) {
        vec3 o2, d2;
        camera_ray(sample_ndc(ivec2(hi_at % scene.grid.x, hi_at / scene.grid.x)), o2, d2);
        vec4 there = back_in[hi_at];
        float along = dot(inside, there.xyz);
        if (abs(along) < 1e-4) break;
        vec3 p = entry + inside * max(dot(o2 + d2 * there.w - entry, there.xyz) / along, 0.0);
        int p_at;
        if (outside_of(p, p_at) == 2) break;
        hi_at = p_at;
        exit_normal = back_in[hi_at].xyz;
      }
      if (dot(exit_normal, inside) < 0.0) exit_normal = -exit_normal;  // outwards along the way out
      float cos2 = min(1.0, dot(inside, exit_normal));
      float leave = fresnel(cos2, ior, 1.0);
      vec3 out_dir = refract(inside, -exit_normal, ior);
      vec3 transmitted = leave < 1.0 ? environment(out_dir) : vec3(0.0);
      vec3 internal = environment(reflect(inside, -exit_normal));  // one internal bounce, looked up at once
      colour = reflectance * mirrored +
               (1.0 - reflectance) * scene.tint.rgb * ((1.0 - leave) * transmitted + leave * internal);
    }
  }
  colour_out[k] = vec4(colour, 1.0);
  aov_out[k] = vec4(n, front.w);
  aov2_out[k] = vec4(reflectance, surface.xy, 0.0);
}
