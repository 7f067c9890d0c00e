// file_bytes.h (internal): reading a whole input file, for the loaders.
#pragma once

#include <string>

namespace toonkit {

// The whole file; throws toonkit::Error naming `path` when it cannot be read.
std::string read_file_bytes(const std::string& path);

// The extension of `path` in lower case, with its dot (".glb"), or "".
std::string lower_extension(const std::string& path);

}  // namespace toonkit
