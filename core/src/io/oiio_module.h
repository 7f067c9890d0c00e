// oiio_module.h: the boundary between libtoonkit and toonkit_oiio.so, the
// module that holds every call into OpenImageIO (core/oiio/oiio_module.cpp).
//
// Debian's libOpenImageIO links about 250 libraries (OpenCV, GDAL, FFmpeg,
// DCMTK, ...); loading them costs a good part of a second of CPU and some
// hundred MB of resident memory in every process that links it, whatever it
// does (docs/performance.md, "I/O"). libtoonkit
// therefore does not link it: image_io.cpp dlopens this module the first
// time a TIFF or JPEG is written or any image is read. EXR files are written
// through OpenEXR's own module (exr_module.h) and PNG files by libpng
// (png_writer.h), which is light.
//
// Both sides are built together by this project (same compiler, same
// libstdc++), so the table passes C++ types; kOiioModuleVersion guards a stale
// module left in an install folder.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace toonkit::oiio_module {

inline constexpr uint32_t kVersion = 2;

// An 8- or 16-bit display image to write, interleaved, with the metadata
// OpenImageIO's writers turn into the file's tags.
struct DisplayImage {
    int width = 0, height = 0, channels = 0;
    bool sixteen_bit = false;
    const void* pixels = nullptr;
    std::string color_space;          // oiio:ColorSpace: "sRGB" or "linear"
    bool unassociated_alpha = false;  // oiio:UnassociatedAlpha
    int jpeg_quality = -1;            // CompressionQuality, when >= 0
    bool zip_compression = false;     // compression "zip" (TIFF)
};

// Any image OpenImageIO reads, as float pixels, interleaved.
struct ReadImage {
    int width = 0, height = 0, channels = 0;
    std::vector<float> pixels;
    std::vector<std::string> channel_names;
    int alpha_channel = -1;
    bool integer_display = false;  // 8/16-bit codes of a display format (not EXR)
    std::string color_space;       // oiio:ColorSpace as found
    float gamma = 0.0f;            // oiio:Gamma as found, 0 when absent
};

// Each returns false with `error` set when OpenImageIO fails.
struct Functions {
    uint32_t version;
    bool (*write_display)(const std::string& path, const DisplayImage& image, std::string& error);
    bool (*read)(const std::string& path, ReadImage& out, std::string& error);
};

}  // namespace toonkit::oiio_module

// The module's one exported symbol.
extern "C" const toonkit::oiio_module::Functions* toonkit_oiio_module();
