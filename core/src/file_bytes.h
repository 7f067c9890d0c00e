// file_bytes.h (internal): reading a whole input file, and sizing the
// arrays a loader fills, for the loaders.
#pragma once

#include "toonkit/image.h"  // prefault_pages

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

// v.reserve(n), with the new storage's pages faulted in by one call: a
// loader's arrays are megabytes, written once, and page by page their first
// touch cost more than the parse (image.h's PixelAllocator has the figures).
template <typename T>
void reserve_prefaulted(std::vector<T>& v, size_t n) {
    v.reserve(n);
    if (v.capacity() * sizeof(T) >= (size_t(64) << 10)) prefault_pages(v.data(), v.capacity() * sizeof(T));
}

}  // namespace toonkit
