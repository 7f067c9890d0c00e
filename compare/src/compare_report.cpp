// compare_report.cpp: `toonkit compare --report DIR`, a page to look at rather
// than read: ours, the reference and the amplified difference side by side,
// in one row at any window width
// (DIR/ours.png, DIR/reference.png, DIR/difference.png) under the metrics, in
// DIR/index.html. The pictures come from compare.cpp, drawn from the masks
// the metrics were measured on.
#include "compare_internal.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/math.h"
#include "toonkit/svg.h"

#include <cstdio>
#include <filesystem>
#include <string>

namespace toonkit {

namespace {

const char* mode_name(CompareMode mode) {
    switch (mode) {
    case CompareMode::Fill: return "fill";
    case CompareMode::Lines: return "lines";
    case CompareMode::Normals: return "normals";
    case CompareMode::Depth: return "depth";
    case CompareMode::Motion: return "motion";
    }
    return "?";
}

// The pictures hold display values; write_image encodes linear to sRGB, so
// decode them first and the PNG stores exactly the values drawn.
void write_display_png(const std::string& path, const ImageRGBA& display) {
    ImageRGBA linear(display.width(), display.height());
    const size_t n = size_t(display.width()) * display.height();
    for (size_t i = 0; i < n; ++i) {
        const float* s = display.data() + i * 4;
        float* d = linear.data() + i * 4;
        for (int c = 0; c < 3; ++c) d[c] = srgb_to_linear(s[c]);
        d[3] = s[3];
    }
    write_image(path, linear);
}

}  // namespace

void write_compare_report(const std::string& dir, const std::string& ours, const std::string& reference,
                          const CompareOptions& options, const Metrics& metrics) {
    const compare_detail::Comparison c = compare_detail::compare_file_pair(ours, reference, options, true);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw Error(located(dir, "", "cannot create the report folder: " + ec.message()));
    write_display_png(dir + "/ours.png", c.pictures.ours);
    write_display_png(dir + "/reference.png", c.pictures.reference);
    write_display_png(dir + "/difference.png", c.pictures.difference);

    // The three pictures share the page's width in one row, each scaled to a
    // third of it (a click opens it at full size), so the difference is
    // beside the two images it compares at any window width, not below
    // them off screen; they stay pixelated, not smoothed, when scaled up.
    std::string page;
    page += "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>toonkit compare: " +
            xml_escaped(ours) + "</title>\n<style>body{font-family:sans-serif;margin:1em}"
            ".pictures{display:grid;grid-template-columns:repeat(3,minmax(0,1fr));gap:1em;margin:1em 0}"
            "figure{margin:0;min-width:0}figure a{display:block}"
            "img{display:block;width:100%;height:auto;box-sizing:border-box;border:1px solid #888;"
            "background:repeating-conic-gradient(#ccc 0 25%,#fff 0 50%) 0 0/16px 16px;"
            "image-rendering:pixelated}td{padding:0 1em 0 0}</style></head><body>\n";
    page += "<h1>toonkit compare, mode " + std::string(mode_name(options.mode)) + "</h1>\n";
    page += "<p>ours: " + xml_escaped(ours) +
            (options.our_twin.empty() ? ""
                                      : " (lines against its no-lines twin " + xml_escaped(options.our_twin) + ")") +
            "<br>reference: " + xml_escaped(reference) +
            (options.reference_twin.empty()
                 ? ""
                 : " (lines against its no-lines twin " + xml_escaped(options.reference_twin) + ")") +
            "</p>\n<table>\n";
    for (const auto& [name, value] : metrics) {
        char buffer[64];
        std::snprintf(buffer, sizeof buffer, "%.6g", value);
        page += "<tr><td>" + xml_escaped(name) + "</td><td>" + buffer + "</td></tr>\n";
    }
    page += "</table>\n<div class=\"pictures\">\n";
    for (const char* which : {"ours", "reference", "difference"}) {
        const std::string file = std::string(which) + ".png";
        page += "<figure><a href=\"" + file + "\"><img src=\"" + file + "\" alt=\"" + which + "\" width=\"" +
                std::to_string(c.pictures.ours.width()) + "\" height=\"" + std::to_string(c.pictures.ours.height()) +
                "\"></a><figcaption>" + which + "</figcaption></figure>\n";
    }
    page += "</div>\n<p>difference: " + xml_escaped(c.pictures.legend) + ".</p>\n</body></html>\n";
    write_file_atomic(dir + "/index.html", page);
}

void write_temporal_report(const std::string& dir, const std::vector<std::string>& labels,
                           const std::vector<TemporalResult>& results, const TemporalOptions& options) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw Error(located(dir, "", "cannot create the report folder: " + ec.message()));
    const bool lines = options.measure == TemporalMeasure::Lines;
    auto value_of = [&](const TemporalPair& p) { return lines ? p.line_flicker : p.band_flicker; };
    auto number = [](double v) {
        char buffer[64];
        std::snprintf(buffer, sizeof buffer, "%.6g", v);
        return std::string(buffer);
    };
    std::string page;
    page += "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>toonkit compare: temporal</title>\n"
            "<style>body{font-family:sans-serif;margin:1em}td,th{padding:0 1em 0 0;text-align:right}"
            "th:first-child,td:first-child{text-align:left}</style></head><body>\n";
    page += "<h1>toonkit compare, temporal " + std::string(lines ? "line" : "band") + " flicker</h1>\n";
    page += lines ? "<p>line_flicker: the share of tracked line pixels, frame t to t + 1 and back, with no line "
                    "pixel of the other frame within " + number(options.tolerance_px) +
                        " px of where they were carried (disoccluded pixels left out).</p>\n"
                  : "<p>band_flicker: of the tracked surface points whose N.L stayed within one step of the ramp, "
                    "the share whose band changed.</p>\n";
    // Summaries side by side.
    page += "<table><tr><th>metric</th>";
    for (const auto& label : labels) page += "<th>" + xml_escaped(label) + "</th>";
    page += "</tr>\n";
    for (const auto& [name, v] : results.front().summary) {
        page += "<tr><td>" + xml_escaped(name) + "</td>";
        for (const auto& r : results) {
            auto it = r.summary.find(name);
            page += "<td>" + (it == r.summary.end() ? std::string("") : number(it->second)) + "</td>";
        }
        page += "</tr>\n";
    }
    page += "</table>\n";
    // Chart: per pair, each sequence's flicker.
    const size_t pairs = results.front().pairs.size();
    double top = 1e-6;
    for (const auto& r : results)
        for (const auto& p : r.pairs) top = std::max(top, value_of(p));
    const double width = 720, height = 240, left = 50, bottom = 30;
    const char* colours[] = {"#c0392b", "#2c3e50", "#27ae60", "#8e44ad"};
    page += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + number(width + left + 10) + "\" height=\"" +
            number(height + bottom + 10) + "\">\n";
    page += "<line x1=\"" + number(left) + "\" y1=\"" + number(height) + "\" x2=\"" + number(left + width) +
            "\" y2=\"" + number(height) + "\" stroke=\"#888\"/>\n";
    page += "<text x=\"0\" y=\"12\" font-size=\"11\">" + number(top) + "</text><text x=\"0\" y=\"" +
            number(height) + "\" font-size=\"11\">0</text>\n";
    for (size_t s = 0; s < results.size(); ++s) {
        std::string points;
        for (size_t k = 0; k < results[s].pairs.size(); ++k) {
            const double x = left + (pairs > 1 ? width * double(k) / double(pairs - 1) : 0.0);
            const double y = height - height * value_of(results[s].pairs[k]) / top;
            points += number(x) + "," + number(y) + " ";
        }
        page += "<polyline fill=\"none\" stroke-width=\"1.5\" stroke=\"" + std::string(colours[s % 4]) +
                "\" points=\"" + points + "\"/>\n";
        page += "<text x=\"" + number(left + 10 + 200.0 * double(s)) + "\" y=\"" + number(height + 22) +
                "\" font-size=\"12\" fill=\"" + colours[s % 4] + "\">" + xml_escaped(labels[s]) + "</text>\n";
    }
    page += "</svg>\n";
    // Per pair.
    page += "<table><tr><th>frames</th>";
    for (const auto& label : labels) page += "<th>" + xml_escaped(label) + "</th>";
    page += "</tr>\n";
    for (size_t k = 0; k < pairs; ++k) {
        const TemporalPair& first = results.front().pairs[k];
        page += "<tr><td>" + std::to_string(first.frame) + " to next</td>";
        for (const auto& r : results) page += "<td>" + (k < r.pairs.size() ? number(value_of(r.pairs[k])) : "") + "</td>";
        page += "</tr>\n";
    }
    page += "</table>\n</body></html>\n";
    write_file_atomic(dir + "/index.html", page);
}

}  // namespace toonkit
