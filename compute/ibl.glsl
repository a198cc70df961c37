// Image-based lighting: GGX and the split sum's terms (docs/CONVENTIONS.md, Image-based lighting).
// All in a frame where n = +z unless a function says otherwise.
#ifndef KILN_IBL_GLSL
#define KILN_IBL_GLSL

const float IBL_PI = 3.14159265358979;

// Smith's height-correlated visibility V = G2 / (4 NoV NoL) (Heitz 2014).
float smith_visibility(float nov, float nol, float a2) {
  float gv = nol * sqrt(nov * nov * (1.0 - a2) + a2);
  float gl = nov * sqrt(nol * nol * (1.0 - a2) + a2);
  return 0.5 / (gv + gl);
}

// The half vector whose GGX CDF in cos(theta_h) is xi, at azimuth phi: tan^2 = a2 xi / (1 - xi),
// in this form so that small roughness keeps its digits.
vec3 ggx_half_vector(float xi, float phi, float a2) {
  float t2 = a2 * xi / (1.0 - xi);
  float c = inversesqrt(1.0 + t2);
  float s = sqrt(t2) * c;
  return vec3(s * cos(phi), s * sin(phi), c);
}

// The specular lobe at v = n as a function of t = n.l > 0: (f, f', f'') in t, with f = D(h) t,
// where (n.h)^2 = (1 + t) / 2; q = (n.h)^2 (a2 - 1) + 1 in a form that keeps its digits near t = 1.
vec3 ggx_lobe(float t, float a2) {
  float q = 0.5 * ((1.0 - t) + (1.0 + t) * a2);
  float d = a2 / (IBL_PI * q * q), g = (a2 - 1.0) / q;
  return vec3(d * t, d * (1.0 - t * g), d * g * (1.5 * t * g - 2.0));
}

// A right-handed frame (t, b, n) about the unit vector n, continuous away from n = -z.
mat3 frame_about(vec3 n) {
  vec3 up = abs(n.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
  vec3 t = normalize(cross(up, n));
  return mat3(t, cross(n, t), n);
}

#endif
