#pragma once
// Outputs are written under a temporary name in their destination folder and renamed into
// place, so no reader ever sees a partial file.
#include <filesystem>

namespace kiln::io {

// ".NAME.kiln-tmp-PID-N.EXT" beside `path`: unique within and across processes, and keeping the
// extension, by which OIIO picks the format.
std::filesystem::path temporary_path(const std::filesystem::path& path);

}  // namespace kiln::io
