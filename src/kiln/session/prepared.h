#pragma once
// The entries of a bake, each with its plan (Session::prepare), for Session::run and a BakeRun.
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "kiln/bakers/baker.h"
#include "kiln/session/session.h"

namespace kiln {

struct Session::Prepared {
  std::vector<std::size_t> order;  // the entries that run
  std::map<std::string, bakers::BakePlan> plans;
  std::map<std::string, int> consumers;                                   // entries still to run that use each result
  std::map<std::string, std::map<std::string, const job::Entry*>> fused;  // the inputs each evaluates itself
};

}  // namespace kiln
