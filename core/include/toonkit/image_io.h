// toonkit/image_io.h: reading and writing images (OpenImageIO and OpenEXR).
//
// Display images (PNG, TIFF, JPEG) are written sRGB-encoded from linear RGBA,
// through OpenImageIO; EXR gets float channels as they are, ZIP-compressed,
// with docs/design.md's names, through OpenEXR. Every write goes to a temporary
// file in the destination's folder and is renamed into place, so a reader
// sees the old file or the whole new one.
//
// OpenImageIO lives in a module of its own (toonkit_oiio.so), loaded the
// first time a display image is written or any image is read: Debian's build
// of it brings some 250 libraries, about 0.5 s of CPU to load, which a
// process that writes only EXR (or lists plugins) does not pay.
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/image.h"

#include <map>
#include <string>
#include <vector>

namespace toonkit {

struct WriteOptions {
    int bits = 8;                 // PNG and TIFF: 8 or 16
    // zlib level 0..9. 2 by default: flat cel bands compress well at any
    // level, and the time goes up faster than the size goes down
    // (docs/performance.md, "PNG compression").
    int png_compression = 2;
    int jpeg_quality = 95;
    // The colour is signed, in [-1, 1] (a normal map, Frame::signed_fill): a
    // PNG stores 0.5 + 0.5 v as linear codes tagged gAMA 1.0 (a normal map's
    // usual encoding, which read_image_planes reads back as linear); EXR keeps
    // the values as they are; TIFF and JPEG are refused (they carry no tag
    // that says the codes are linear).
    bool signed_values = false;
};

// The names of WriteOptions' fields in a caller's own terms (a command-line
// flag, a keyword argument), for the messages of write_options_problem.
struct WriteOptionNames {
    std::string bits = "bits";
    std::string png_compression = "png_compression";
    std::string jpeg_quality = "jpeg_quality";
};

// What is wrong with `options`, as "bits: 12 must be 8 or 16", or "" when
// nothing is: the one check of the write options, which write_image makes
// and the command line and Python make before they render (so that a bad
// option costs no render).
std::string write_options_problem(const WriteOptions& options, const WriteOptionNames& names = {});

// What write_image would refuse in `path`'s extension, as "unknown image
// extension '.bmp' (use .png, ...)", or "" when it takes it.
std::string image_extension_problem(const std::string& path);

// Linear RGBA to a display file chosen by extension (.png .tif .tiff .jpg .jpeg)
// or to .exr (linear float R G B A).
void write_image(const std::string& path, const ImageRGBA& image, const WriteOptions& options = {});

// Named float planes (all the same size) to an EXR, each read in place (no
// interleaved copy of the frame is made). The order in the file is OpenEXR's
// (sorted by name; OpenImageIO lists A and Z first when reading), not the
// order given: readers find channels by name.
void write_exr(const std::string& path, const std::vector<std::pair<std::string, const Plane*>>& channels);

// Any image OpenImageIO reads, as named float planes: 8/16-bit display files
// are decoded to linear (sRGB, unless the file says it is linear or another
// gamma, as a PNG's gAMA chunk does; alpha is never decoded), EXR channels
// keep their names (R G B A, Depth.V, Normal.X, ...).
std::map<std::string, Plane> read_image_planes(const std::string& path);
// Convenience: an image as linear RGBA (grey replicated, alpha 1 when absent).
ImageRGBA read_image_rgba(const std::string& path);

// Writes `bytes` through a temporary sibling file and an atomic rename.
void write_file_atomic(const std::string& path, const std::string& bytes);
// Throws toonkit::Error when `output` names the same file as any of `inputs`.
void refuse_overwriting_inputs(const std::string& output, const std::vector<std::string>& inputs);

}  // namespace toonkit
