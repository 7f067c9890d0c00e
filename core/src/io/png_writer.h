// png_writer.h: PNG files written with libpng directly.
//
// PNG was written through OpenImageIO, whose PNG writer is libpng too; but
// loading Debian's libOpenImageIO (about 250 libraries, oiio_module.h) cost
// about 400 ms of every `toonkit render` that wrote a PNG, half of the whole
// run on the 201k-triangle dragon. This writer puts the same chunks in the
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
    // faster and smaller: at level 6, 640x480, the 201k dragon's toon frame
    // 9.5 ms and 46 KB against 14.6 ms and 65 KB, the teapot's 4.7 ms and
    // 6.8 KB against 10.5 ms and 7.9 KB; a depth-map gradient 9.2 ms and
    // 45 KB against 19.7 ms and 43 KB.
    bool unfiltered = false;
};

// Writes `image` to `path` (created or truncated). Returns false with the
// reason in `error` (libpng's or the system's) when the file could not be
// written; a partly written file is left for the caller to remove.
bool write(const std::string& path, const Image& image, std::string& error);

}  // namespace toonkit::png
