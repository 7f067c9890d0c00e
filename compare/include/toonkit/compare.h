// toonkit/compare.h: the metrics of docs/design.md ("Metrics"), shared by
// `toonkit compare`, toonkit.compare() in Python, the reference tests and the
// benchmark.
//
//   fill:    on pixels covered in both images and farther than 1 px from any
//            line in either: mean absolute error (8-bit units), the fraction
//            differing by more than 2/255 ("band disagreement"); coverage IoU.
//   lines:   both binarized (alpha or darkness over 0.5); precision = share of
//            our line pixels within t px of a reference line pixel, recall the
//            converse, F1; mean chamfer distance. t = 1.5 px by default.
//   normals: mean and 99th-percentile angle (degrees) on interior pixels.
//   depth:   mean and max relative error on interior pixels.
//   motion:  end-point error (px) of the vectors to the previous and the next
//            frame (toonkit's motion.*, Blender's Vector.*: one convention,
//            toonkit/motion.h) on interior pixels: mean, p95, p99, max.
#pragma once

#include "toonkit/image.h"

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
};

// Metric name -> value, plus "pixels" (how many pixels were measured).
using Metrics = std::map<std::string, double>;

Metrics compare_images(const PlaneSet& ours, const PlaneSet& reference, const CompareOptions& options);
Metrics compare_files(const std::string& ours, const std::string& reference, const CompareOptions& options);

// Writes DIR/index.html with ours, the reference and an amplified difference
// side by side (PNG files next to it).
void write_compare_report(const std::string& dir, const std::string& ours, const std::string& reference,
                          const CompareOptions& options, const Metrics& metrics);

}  // namespace toonkit
