// The bridge for the headers that glslang and the C++ compiler both read (compute/*_shared.h):
// each kernel family's push-constant and uniform structs, specialisation-constant ids, enum
// values and sizes are written there once, in the common subset of GLSL and C++.
//
// In C++ the GLSL types such a struct may use get GLSL's alignment (std140 and std430 agree on
// these). vec3 and bool are left out on purpose: their block layouts differ from any C++ type,
// so a shared struct that used one would not compile on the C++ side. Uniform (std140) structs
// hold only 16-byte members (vec4, ivec4 and arrays of them), whose layout is the same in both.
#ifndef KILN_SHARED_H
#define KILN_SHARED_H

#ifdef __cplusplus
#include <cstdint>

namespace kiln::shader {
using uint = std::uint32_t;
// Components by index as well, as GLSL's v[i].
template <typename T, int N, int Align>
struct alignas(Align) Vector {
  T v[N];
  T& operator[](int i) { return v[i]; }
  const T& operator[](int i) const { return v[i]; }
};
using vec2 = Vector<float, 2, 8>;
using vec4 = Vector<float, 4, 16>;
using ivec2 = Vector<std::int32_t, 2, 8>;
using ivec4 = Vector<std::int32_t, 4, 16>;
}  // namespace kiln::shader

#define KILN_SHADER_BEGIN namespace kiln::shader {
#define KILN_SHADER_END }
#else
#define KILN_SHADER_BEGIN
#define KILN_SHADER_END
#endif

#endif
