// png_writer.h: PNG files written with libpng directly.
//
// OpenImageIO's PNG writer is libpng too, but loading Debian's
// libOpenImageIO (oiio_module.h) costs more than a whole render of a mid-size
// scene. This writer puts the same chunks in the
// file: sRGB (with the gAMA and cHRM that stand for it, for readers that know
// no sRGB chunk) for display colour, gAMA 1.0 for linear values.
#pragma once

#include <string>

namespace toonkit::png {

struct Image {
    int width = 0, height = 0, channels = 0;  // channels: 3 (RGB) or 4 (RGBA, straight alpha)
    bool sixteen_bit = false;                 // pixels are uint16_t when set, uint8_t otherwise
    const void* pixels = nullptr;             // interleaved, rows top to bottom, native byte order
    bool linear = false;                      // gAMA 1.0 when set, sRGB otherwise
    int compression = 6;                      // zlib level 0..9
    // Rows stored unfiltered instead of libpng's per-row choice among its
    // five filters. For 8-bit cel-shaded frames (flat bands) that is both
    // faster and smaller (docs/performance.md, "I/O").
    bool unfiltered = false;
};

// Writes `image` to `path` (created or truncated). Returns false with the
// reason in `error` (libpng's or the system's) when the file could not be
// written; a partly written file is left for the caller to remove.
bool write(const std::string& path, const Image& image, std::string& error);

}  // namespace toonkit::png
