#pragma once
// What the ibl baker's files share and no other code includes: its settings (the keys and what
// they come to), the levels of a specular chain, and the plan that plan.cpp makes and run.cpp runs.
#include <cstddef>
#include <optional>
#include <vector>

#include "kiln/bakers/ibl/ibl.h"

namespace kiln::bakers {

struct IblSettings : EnvironmentSettings {
  IblMap map = IblMap::Specular;
  std::optional<int> size_key, mips_key;  // keys size and mips, where given
  bool sh_irradiance = false;             // method = "sh"
  bool convolve = false;
  std::optional<CubeLayout> layout_key;  // key layout, where given
  // What the keys come to:
  int size = 0;  // face size (or the BRDF table's N)
  int mips = 1;  // specular levels
  CubeLayout layout = CubeLayout::HCross;
  bool one_file = false;  // the whole specular chain as one tiled, mip-mapped OpenEXR cube
  int source_face = 0;    // the finest source level, GL faces
};

// An entry's settings: its keys, and the size, levels and layout they come to.
IblSettings ibl_settings(const job::Entry& e);

inline constexpr int kIrradianceSourceFace = 32;  // the exact convolution's source: 6 x 32^2 texels

// The faces of level m: max(1, size >> m) texels.
int level_face(const IblSettings& s, int m);
// The perceptual roughness of level m: m / (mips - 1), 0 for a chain of one level.
double level_roughness(const IblSettings& s, int m);
// The rows of level m in the specular result, which stacks the levels' face stacks, each level in
// the first max(1, size >> m) columns.
int level_first_row(const IblSettings& s, int m);
// One level's output parts: six face files, or one image in its layout.
inline std::size_t parts_per_level(const IblSettings& s) { return s.layout == CubeLayout::Faces ? 6 : 1; }

struct IblPlan {
  IblSettings settings;
  EnvLayout from;
  EnvmapOptions options;                     // the input's turn (rotate)
  std::optional<ConversionPlan> conversion;  // the input to GL faces at settings.source_face; none
                                             // where SH are projected from a lat-long's own texels
  gpu::BufferList work;                      // the second phase: the kernels
  gpu::BufferList::Id bright = 0, moments = 0, irradiance = 0, nodes = 0, tree = 0;
  std::vector<gpu::BufferList::Id> levels;  // specular levels 1.. (0 is the source's)
  std::vector<ConversionPlan> openexr;      // per level: GL faces -> OpenEXR's cube
  int tree_levels = 0;                      // of the specular moment tree
};

BakePlan prepare_ibl(const job::Entry& e, const PlanInputs& in);
TaskResult run_ibl(gpu::Context& ctx, const job::Entry& e, const IblPlan& plan, const BakeInputs& in, const Log& log);

}  // namespace kiln::bakers
