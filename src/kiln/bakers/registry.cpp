#include <algorithm>

#include "kiln/bakers/baker.h"
#include "kiln/bakers/bump.h"
#include "kiln/bakers/envmap.h"
#include "kiln/bakers/ibl.h"
#include "kiln/bakers/noise.h"
#include "kiln/bakers/preview.h"
#include "kiln/bakers/rd.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

namespace {

// A placeholder in `output` or `export` that none of the entry's parts fills would be written
// into a file's name as it is (n_{frame}.exr): refused at the key, after the kind's own checks,
// which say more where they know more.
void require_filled_placeholders(const job::Entry& e, const job::OutputSet& parts) {
  std::string fills;  // the placeholders the parts do fill, for the message
  for (std::string_view p : job::kPlaceholders)
    for (const auto& part : parts)
      if (std::any_of(part.values.begin(), part.values.end(), [&](const auto& v) { return v.first == p; })) {
        fills += concat(fills.empty() ? "" : ", ", p);
        break;
      }
  for (const char* key : {"output", "export"}) {
    if (!e.has(key)) continue;
    for (std::string_view p : job::kPlaceholders)
      if (job::holds(e.text(key), p) && fills.find(p) == std::string::npos)
        throw e.key_error(
            key, concat("holds ", p, ", which this ", e.kind, " entry does not fill (",
                        fills.empty() ? std::string("it writes one file") : concat("its files are named by ", fills),
                        "): it would be part of the file's name"));
  }
}

Baker checked(Baker b) {
  b.schema.validate = [own = b.schema.validate, outputs = b.outputs](const job::Entry& e) {
    if (own) own(e);
    require_filled_placeholders(e, outputs ? outputs(e) : job::OutputSet{{}});
  };
  return b;
}

}  // namespace

const std::vector<Baker>& all_bakers() {
  static const std::vector<Baker> bakers = {checked(noise_baker()), checked(bump_baker()), checked(envmap_baker()),
                                            checked(ibl_baker()),   checked(rd_baker()),   checked(preview_baker())};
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
