#include <algorithm>

#include "kiln/bakers/baker.h"
#include "kiln/bakers/bump/bump.h"
#include "kiln/bakers/envmap/envmap.h"
#include "kiln/bakers/ibl/ibl.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/bakers/preview/preview.h"
#include "kiln/bakers/rd/rd.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

const std::vector<Baker>& all_bakers() {
  static const std::vector<Baker> bakers = {noise_baker(), bump_baker(), envmap_baker(),
                                            ibl_baker(),   rd_baker(),   preview_baker()};
  return bakers;
}

const Baker* find_baker(const std::string& kind) {
  for (const auto& b : all_bakers())
    if (b.schema.kind == kind) return &b;
  return nullptr;
}

std::vector<job::KindSchema> all_schemas() {
  std::vector<job::KindSchema> out;
  for (const auto& b : all_bakers()) out.push_back(b.schema);
  return out;
}

}  // namespace kiln::bakers
