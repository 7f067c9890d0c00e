// toonkit/compositor.h: lines over fill over background.
//
// All buffers are at the working (supersampled) resolution; the pipeline
// filters the result down afterwards, which is what anti-aliases the fill's
// silhouette. Lines are anti-aliased here (a box-filtered edge around each
// stroke piece, unless the line set's `antialias` is false): compositor.cpp
// gives the coverage of each piece.
#pragma once

#include "toonkit/image.h"
#include "toonkit/lines.h"
#include "toonkit/strokes.h"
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
    // What the line sets draw (strokes and masks in working pixels), the
    // first lowest. Null or empty: no lines.
    const std::vector<LineSetStrokes>* line_sets = nullptr;
    Vec4 background{1.0f, 1.0f, 1.0f, 1.0f};
};

// out = lines over (fill over background), straight (not premultiplied)
// RGBA. Each line set is one shape: its coverage L is the largest any of its
// pieces or widened masks gives a pixel, painted with that piece's colour c
// and alpha a (strokes.h); the sets are composited over each other in order,
// line alpha l = L a over the ones below, and the result over the base:
// alpha = l + (coverage + bg.a (1 - coverage)) (1 - l).
ImageRGBA composite(const CompositeInput& input);
// The same into `out`, which has the image's size and may be *input.fill
// itself (composited in place, without a new image). Throws toonkit::Error
// for another size.
void composite(const CompositeInput& input, ImageRGBA& out);

// The coverage the compositor gives `strokes` alone (their pieces combined
// by max, in working pixels, hard or soft as `antialias` says; paint and
// alpha left out), as a plane of `width` x `height`: a detector's edge mask
// for the AOVs.
Plane stroke_coverage(const std::vector<Stroke>& strokes, int width, int height, bool antialias);

// Box-filters a working-resolution image down by `factor` per axis
// (averaging premultiplied colour). Factor 1 gives the image as it is (the
// rvalue overload then returns it without a copy).
ImageRGBA downsample(const ImageRGBA& big, int factor);
ImageRGBA downsample(ImageRGBA&& big, int factor);

}  // namespace toonkit
