// compare_internal.h: what compare.cpp hands compare_report.cpp besides the
// numbers: the three pictures of a comparison (ours, the reference, the
// amplified difference), drawn from the very masks and per-pixel errors the
// metrics were computed on, so the page shows what was measured.
#pragma once

#include "toonkit/compare.h"

#include <string>
#include <vector>

namespace toonkit::compare_detail {

// A binary mask, one byte per pixel, row-major like a Plane.
using Mask = std::vector<uint8_t>;

// Euclidean distance from every pixel centre to the nearest pixel set in
// `sites` (exact: Felzenszwalb and Huttenlocher's 1D squared-distance
// transform, along rows, then along columns). +inf everywhere when `sites`
// is empty.
Plane distance_to(const Mask& sites, int width, int height);

// The width of the ink at each line pixel (0 elsewhere), in px: the length of
// the run of line pixels through the pixel's centre along the line's normal
// there (compare.cpp, "Line widths", says how the normal is found).
Plane line_widths(const Mask& line, int width, int height);

// How strongly each pixel of an image is a line, as the lines mode reads an
// image without a twin: the largest of its edges.* planes; else (1 -
// luminance) x alpha of R G B; else alpha. Errors name `name`. (Temporal
// measures line passes with it, and does not refuse a filled one.)
Plane line_strength(const PlaneSet& planes, const std::string& name);

// The pictures are display-referred values in [0, 1] (what the PNG shows);
// compare_report.cpp turns them back into linear for write_image.
struct ComparisonPictures {
    ImageRGBA ours, reference, difference;
    std::string legend;  // one sentence: how to read `difference`
};

struct Comparison {
    Metrics metrics;
    ComparisonPictures pictures;  // empty unless asked for
};

// True unless the file is an EXR: its R G B normals are encoded 0.5 + 0.5 n.
bool is_display_file(const std::string& path);

// One image of a comparison: its planes, its name for messages, whether it
// was read from a display file, and (lines) its no-lines twin and the twin's
// name.
struct ComparedImage {
    const PlaneSet& planes;
    std::string name;
    bool display = false;
    const PlaneSet* twin = nullptr;
    std::string twin_name;
};

// compare_images with names for the messages ("<name>: no channel ..."),
// and, when `with_pictures`, the pictures.
Comparison compare_named(const ComparedImage& ours, const ComparedImage& reference,
                         const CompareOptions& options, bool with_pictures);

// compare_files, with the pictures when asked for: reads both files and the
// twins the options name.
Comparison compare_file_pair(const std::string& ours, const std::string& reference, const CompareOptions& options,
                             bool with_pictures);

}  // namespace toonkit::compare_detail
