#pragma once
// `kiln bake --preview`: a PNG thumbnail beside each EXR a job writes, and the job's contact sheet.
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

// Thumbnails (NAME.thumb.png beside NAME.exr, at most `max_side` texels a side) of every EXR of
// the tasks baked or up to date, each remade only when its EXR's recipe hash changed; and, when
// `sheet` is set, OUTPUT_DIR/JOBNAME.contact.png with all of them, captioned. Returns what it wrote.
std::vector<OutputReport> write_thumbnails(const job::Job& job, const std::vector<PlannedTask>& tasks, int max_side,
                                           bool sheet, const Log& log);

}  // namespace kiln
