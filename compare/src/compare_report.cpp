// compare_report.cpp: `toonkit compare --report DIR`, a page to look at rather
// than read: ours, the reference and the amplified difference side by side
// (DIR/ours.png, DIR/reference.png, DIR/difference.png) under the metrics, in
// DIR/index.html. The pictures come from compare.cpp, drawn from the masks
// the metrics were measured on.
#include "compare_internal.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/math.h"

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

std::string html_escaped(const std::string& text) {
    std::string out;
    for (char ch : text) {
        switch (ch) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        default: out += ch;
        }
    }
    return out;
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
    using compare_detail::is_display_file;
    const compare_detail::Comparison c =
        compare_detail::compare_named(read_image_planes(ours), ours, is_display_file(ours), read_image_planes(reference),
                                      reference, is_display_file(reference), options, true);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw Error(located(dir, "", "cannot create the report folder: " + ec.message()));
    write_display_png(dir + "/ours.png", c.pictures.ours);
    write_display_png(dir + "/reference.png", c.pictures.reference);
    write_display_png(dir + "/difference.png", c.pictures.difference);

    std::string page;
    page += "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>toonkit compare: " +
            html_escaped(ours) + "</title>\n<style>body{font-family:sans-serif;margin:1em}"
            "figure{display:inline-block;margin:0 1em 1em 0;vertical-align:top}"
            "img{border:1px solid #888;background:repeating-conic-gradient(#ccc 0 25%,#fff 0 50%) 0 0/16px 16px;"
            "image-rendering:pixelated}td{padding:0 1em 0 0}</style></head><body>\n";
    page += "<h1>toonkit compare, mode " + std::string(mode_name(options.mode)) + "</h1>\n";
    page += "<p>ours: " + html_escaped(ours) + "<br>reference: " + html_escaped(reference) + "</p>\n<table>\n";
    for (const auto& [name, value] : metrics) {
        char buffer[64];
        std::snprintf(buffer, sizeof buffer, "%.6g", value);
        page += "<tr><td>" + html_escaped(name) + "</td><td>" + buffer + "</td></tr>\n";
    }
    page += "</table>\n";
    for (const char* which : {"ours", "reference", "difference"})
        page += "<figure><img src=\"" + std::string(which) + ".png\"><figcaption>" + which + "</figcaption></figure>\n";
    page += "<p>difference: " + html_escaped(c.pictures.legend) + ".</p>\n</body></html>\n";
    write_file_atomic(dir + "/index.html", page);
}

}  // namespace toonkit
