// toonkit/compositor.h: lines over fill over background.
//
// All buffers are at the working (supersampled) resolution; the pipeline
// filters the result down afterwards, which is what anti-aliases the fill's
// silhouette. Lines are anti-aliased here (coverage of a disc of the line
// width, unless LineStyle::antialias is false).
#pragma once

#include "toonkit/image.h"
#include "toonkit/lines.h"
#include "toonkit/style.h"

#include <vector>

namespace toonkit {

struct CompositeInput {
    const ImageRGBA* fill = nullptr;          // shader output (RGB), working resolution
    // Where the fill holds values: one byte per kTileSize x kTileSize tile,
    // row-major (the rasterizer's tile_has_geometry), nonzero where the
    // shader ran. Elsewhere the fill reads as transparent black and is not
    // read at all (the pipeline does not clear it there). Null: everywhere.
    const std::vector<uint8_t>* fill_tiles = nullptr;
    const Plane* coverage = nullptr;          // G-buffer A
    std::vector<const Plane*> edge_masks;     // image-space edge strengths in [0, 1]
    const std::vector<Polyline>* lines = nullptr;  // object-space lines, working pixels
    LineStyle line_style;
    Vec4 background{1.0f, 1.0f, 1.0f, 1.0f};
    float line_width_px = 1.0f;               // in working pixels
};

// out = lines over (fill over background), straight (not premultiplied)
// RGBA; alpha = line + (coverage + bg.a (1 - coverage)) (1 - line), where
// line is the combined line coverage in [0, 1] (image-space masks combined by
// max, widened to the line width, polylines drawn with the same width).
ImageRGBA composite(const CompositeInput& input);
// The same into `out`, which has the image's size and may be *input.fill
// itself (composited in place, without a new image). Throws toonkit::Error
// for another size.
void composite(const CompositeInput& input, ImageRGBA& out);

// The coverage the compositor gives `lines` alone (capsules of the width,
// in working pixels, hard or soft as `antialias` says), as a plane of
// `width` x `height`: an object-space detector's edge mask for the AOVs.
Plane line_coverage(const std::vector<Polyline>& lines, int width, int height, float line_width_px,
                    bool antialias);

// Box-filters a working-resolution image down by `factor` per axis
// (averaging premultiplied colour). Factor 1 gives the image as it is (the
// rvalue overload then returns it without a copy).
ImageRGBA downsample(const ImageRGBA& big, int factor);
ImageRGBA downsample(ImageRGBA&& big, int factor);

}  // namespace toonkit
