// toonkit/compare.h: the metrics of docs/design.md ("Metrics"), shared by
// `toonkit compare`, toonkit.compare() in Python, the reference tests and the
// benchmark.
//
//   fill:    on pixels covered in both images and farther than 1 px from any
//            line in either: mean absolute error (8-bit units), the fraction
//            differing by more than 2/255 ("band disagreement"); coverage IoU.
//   lines:   both binarized (line strength over 0.5); precision = share of
//            our line pixels within t px of a reference line pixel, recall the
//            converse, F1; mean chamfer distance. t = 1.5 px by default. The
//            strength is toonkit's edges.* masks (an AOV EXR), else the
//            coverage worked out from a render and its no-lines twin, else
//            the darkness of lines on a plain light background or an alpha
//            line pass; a render with its fill (dark areas wider than a line)
//            is refused, since its darkness is not lines. Widths: at the
//            line pixels of either with a line of the other within t, the
//            ink's width across the line in each image: the median and 90th
//            percentile of |ours - reference| (px), the median signed
//            difference, the count (compare.cpp says how a width is measured).
//   normals: mean and 99th-percentile angle (degrees) on interior pixels.
//   depth:   mean and max relative error on interior pixels.
//   motion:  end-point error (px) of the vectors to the previous and the next
//            frame (toonkit's motion.*, Blender's Vector.*: one convention,
//            toonkit/motion.h) on interior pixels: mean, p95, p99, max.
#pragma once

#include "toonkit/image.h"
#include "toonkit/math.h"
#include "toonkit/params.h"

#include <map>
#include <string>
#include <vector>

namespace toonkit {

enum class CompareMode { Fill, Lines, Normals, Depth, Motion };
CompareMode parse_compare_mode(const std::string& name);  // throws on unknown

// The images as named planes (read_image_planes' naming): R G B A for display
// images; N.X/Y/Z, Normal.X/Y/Z, Z, Depth.V ... for EXR.
using PlaneSet = std::map<std::string, Plane>;

struct CompareOptions {
    CompareMode mode = CompareMode::Fill;
    double line_tolerance_px = 1.5;
    // Normals given in Blender's Z-up world are turned into glTF's Y-up
    // ((x, y, z)_gltf = (x, z, -y)_blender) when the channels are Normal.*.
    bool convert_blender_axes = true;
    // Lines: the files of the same renders without lines (compare_files and
    // the report read them; compare_images takes the planes). A side with a
    // twin has the line coverage its lines of `line_color` (linear, the
    // style's lines.color) give over its fill: compositing is linear, so
    // render - twin = coverage x (line colour - twin), exactly, whatever the
    // fill (compare.cpp).
    std::string our_twin, reference_twin;
    Vec3 line_color{0.0f, 0.0f, 0.0f};
};

// Metric name -> value, plus "pixels" (how many pixels were measured).
using Metrics = std::map<std::string, double>;

// `our_twin` and `reference_twin` (lines mode; null: none) are the planes of
// the same renders without lines.
Metrics compare_images(const PlaneSet& ours, const PlaneSet& reference, const CompareOptions& options,
                       const PlaneSet* our_twin = nullptr, const PlaneSet* reference_twin = nullptr);
Metrics compare_files(const std::string& ours, const std::string& reference, const CompareOptions& options);

// ---- temporal coherence -----------------------------------------------------
//
// How much a shot flickers, frame t against frame t + 1 for every pair of
// consecutive frames, pixels carried between the two by the motion AOV
// (toonkit/motion.h), the disoccluded ones left out (temporal.cpp):
//   lines: the share of frame t's tracked line pixels with no line pixel of
//          t + 1 within the tolerance of where they went ("vanished"), of
//          t + 1's with none of t's near where they came from ("appeared"),
//          and both pooled ("line_flicker");
//   bands: of the tracked interior surface points whose N.L (the NdotL AOV)
//          stayed within one step of the toon ramp, the share whose shown
//          band changed ("band_flicker").

enum class TemporalMeasure { Lines, Bands };

struct TemporalOptions {
    TemporalMeasure measure = TemporalMeasure::Lines;
    double tolerance_px = 1.0;  // lines: a line pixel this near a carried one is matched
    double occlusion_px = 1.0;  // a pixel whose way back misses by more is disoccluded
    RampSteps ramp;             // bands: toon's [[index, shade], ...]
};

// One frame of a sequence: its picture (lines: line art, binarized as the
// lines mode does; bands: the fill) and its AOVs (motion, A, Z; for bands
// also albedo and NdotL), with their file names for messages.
struct TemporalFrameData {
    const PlaneSet* image = nullptr;
    std::string image_name;
    const PlaneSet* aovs = nullptr;
    std::string aovs_name;
};

struct TemporalPair {
    int frame = 0;                       // t: the pair is (t, t + 1)
    size_t lines = 0, lines_next = 0;    // tracked line pixels of t and of t + 1
    double vanished = 0, appeared = 0, line_flicker = 0;
    size_t band_points = 0;
    double band_flicker = 0;
};

struct TemporalResult {
    std::vector<TemporalPair> pairs;
    Metrics summary;  // pooled over every pair, and its worst pair
};

TemporalPair temporal_pair(int frame, const TemporalFrameData& now, const TemporalFrameData& next,
                           const TemporalOptions& options);
// `images` and `aovs` are frame patterns (toonkit/sequence.h's frame_path:
// "lines_####.png"), read two frames at a time.
TemporalResult temporal_coherence(const std::string& images, const std::string& aovs, const std::vector<int>& frames,
                                  const TemporalOptions& options);

// Writes DIR/index.html: each sequence's summary side by side, and per pair
// of frames its flicker, as a table and a chart. `labels` name the
// sequences (ours first).
void write_temporal_report(const std::string& dir, const std::vector<std::string>& labels,
                           const std::vector<TemporalResult>& results, const TemporalOptions& options);

// Writes DIR/index.html with ours, the reference and an amplified difference
// side by side (PNG files next to it).
void write_compare_report(const std::string& dir, const std::string& ours, const std::string& reference,
                          const CompareOptions& options, const Metrics& metrics);

}  // namespace toonkit
