// exr_module.h: the boundary between libtoonkit and toonkit_exr.so, the
// module that holds every call into OpenEXR (core/exr/exr_module.cpp).
//
// OpenEXR and the libraries it brings (Imath, IlmThread, Iex) cost a process
// that links them a few milliseconds to map and relocate, a noticeable part
// of a one-frame command that writes a PNG (bench/figures/issue26); so
// image_io.cpp loads this module the first time an EXR is written, as it
// loads OpenImageIO's (oiio_module.h). Both sides are built together, so the
// table passes C++ types; kVersion guards a stale module in an install folder.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace toonkit::exr_module {

inline constexpr uint32_t kVersion = 1;

// One float channel, read in place through its own strides (in bytes).
struct Channel {
    std::string name;
    const float* base;
    size_t x_stride, y_stride;
};

struct Functions {
    uint32_t version;
    // Writes the channels, ZIP compressed, to `path`; false with `error` set
    // when OpenEXR fails.
    bool (*write)(const std::string& path, int width, int height, const std::vector<Channel>& channels,
                  std::string& error);
};

}  // namespace toonkit::exr_module

// The module's one exported symbol.
extern "C" const toonkit::exr_module::Functions* toonkit_exr_module();
