#pragma once
// Outputs are written under a temporary name in their destination folder and renamed into
// place, so no reader ever sees a partial file.
#include <filesystem>
#include <string_view>

namespace kiln {

// ".NAME.kiln-tmp-PID-N.EXT" beside `path`: unique within and across processes, and keeping the
// extension, by which image libraries pick the format. Removes the temporaries of this path that
// dead kiln processes left behind.
std::filesystem::path temporary_path(const std::filesystem::path& path);

// Writes `text` to `path` through a temporary; `what` names the file in the error (exit 2).
void write_text_file(const std::filesystem::path& path, std::string_view text, std::string_view what);

}  // namespace kiln
