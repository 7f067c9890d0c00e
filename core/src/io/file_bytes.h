// file_bytes.h (internal): reading a whole input file, for the loaders.
#pragma once

#include "toonkit/image.h"  // reserve_prefaulted, for the loaders

#include <string>
#include <vector>

namespace toonkit {

// The whole file; throws toonkit::Error naming `path` when it cannot be read.
std::string read_file_bytes(const std::string& path);

// The same, into `out`, for tinygltf's external buffers (its FsCallbacks'
// ReadWholeFile): false with the reason appended to `error`.
bool read_file_into(std::vector<unsigned char>& out, std::string& error, const std::string& path);

// The extension of `path` in lower case, with its dot (".glb"), or "".
std::string lower_extension(const std::string& path);

}  // namespace toonkit
