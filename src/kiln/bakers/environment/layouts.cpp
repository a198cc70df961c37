// The environment maps' layouts: where a cube's faces lie in an image, the GL face table's
// directions, the turn that rotate and mirror make, and the taps a resampling takes by the two
// resolutions.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/environment/environment.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

const EnumTable<CubeLayout>& cube_layouts() {
  static const EnumTable<CubeLayout> table = {{"faces", CubeLayout::Faces},
                                              {"hcross", CubeLayout::HCross},
                                              {"vcross", CubeLayout::VCross},
                                              {"strip", CubeLayout::Strip},
                                              {"openexr", CubeLayout::OpenExr}};
  return table;
}

std::string layout_name(CubeLayout l) { return std::string(cube_layouts().word(l)); }

namespace {

// Texels that cover the sphere once, for comparing resolutions (a sphere map uses its disc).
double texels_on_sphere(const EnvLayout& l) {
  switch (l.mapping) {
    case EnvMapping::Cube:
    case EnvMapping::CubeOpenExr: return 6.0 * l.face * l.face;
    case EnvMapping::Sphere: return 0.7853981633974483 * l.width * l.height;
    default: return double(l.width) * l.height;
  }
}

}  // namespace

std::string EnvLayout::describe() const {
  switch (mapping) {
    case EnvMapping::LatLong: return concat("lat-long ", width, "x", height, " (convention gl)");
    case EnvMapping::LatLongOpenExr: return concat("lat-long ", width, "x", height, " (convention openexr)");
    case EnvMapping::Sphere: return concat("sphere map ", width, "x", height);
    default: return concat("cube (", layout_name(cube), ", ", width, "x", height, ", faces ", face, "x", face, ")");
  }
}

std::array<double, 3> cube_face_direction(int face, double sc, double tc) {
  const auto vec3 = [](double x, double y, double z) { return std::array<double, 3>{x, y, z}; };
  switch (face) { KILN_CUBE_FACE_DIRECTIONS(vec3, sc, tc); }
}

EnvLayout cube_layout(CubeLayout layout, int n) {
  EnvLayout l;
  l.mapping = layout == CubeLayout::OpenExr ? EnvMapping::CubeOpenExr : EnvMapping::Cube;
  l.cube = layout;
  l.face = n;
  // Face squares in units of n: +X -X +Y -Y +Z -Z.
  static const int cross_h[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {3, 1}};
  static const int cross_v[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {1, 3}};
  for (int f = 0; f < 6; ++f) {
    FacePlace& p = l.faces[f];
    p.present = true;
    switch (layout) {
      case CubeLayout::HCross: p.x = cross_h[f][0] * n, p.y = cross_h[f][1] * n; break;
      case CubeLayout::VCross:
        p.x = cross_v[f][0] * n, p.y = cross_v[f][1] * n;
        p.rotated = f == 5;  // so that -Z continues -Y below it
        break;
      case CubeLayout::Strip: p.x = f * n; break;
      default: p.y = f * n; break;  // faces (stacked) and openexr (its own orientation, in the kernel)
    }
  }
  switch (layout) {
    case CubeLayout::HCross: l.width = 4 * n, l.height = 3 * n; break;
    case CubeLayout::VCross: l.width = 3 * n, l.height = 4 * n; break;
    case CubeLayout::Strip: l.width = 6 * n, l.height = n; break;
    default: l.width = n, l.height = 6 * n; break;
  }
  return l;
}

EnvLayout latlong_layout(int width, int height, bool openexr) {
  EnvLayout l;
  l.mapping = openexr ? EnvMapping::LatLongOpenExr : EnvMapping::LatLong;
  l.width = width;
  l.height = height;
  return l;
}

EnvLayout sphere_layout(int size) {
  EnvLayout l;
  l.mapping = EnvMapping::Sphere;
  l.width = l.height = size;
  return l;
}

Turn envmap_turn(const EnvmapOptions& options) {
  const double a = -options.rotate_degrees * 3.14159265358979323846 / 180.0, m = options.mirror ? -1.0 : 1.0;
  return {{{m * std::cos(a), 0, m * std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}}};
}

int auto_taps_per_axis(const EnvLayout& from, const EnvLayout& to) {
  const double ratio = std::sqrt(texels_on_sphere(from) / texels_on_sphere(to));
  return std::clamp(static_cast<int>(std::lround(ratio)), 1, shader::ENVMAP_MAX_TAPS);
}

}  // namespace kiln::bakers
