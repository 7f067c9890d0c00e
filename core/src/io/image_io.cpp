// image_io.cpp: images in and out, always via a temporary sibling file and an
// atomic rename (toonkit/image_io.h). PNG is written with libpng; EXR with
// OpenEXR in the toonkit_exr.so module, TIFF, JPEG and every read through
// OpenImageIO in toonkit_oiio.so, each loaded on first use (exr_module.h and
// oiio_module.h say why).
#include "toonkit/image_io.h"

#include "io/exr_module.h"
#include "io/oiio_module.h"
#include "io/png_writer.h"
#include "io/srgb8.h"
#include "support/modules.h"
#include "memory/pixel_pool.h"
#include "toonkit/error.h"
#include "toonkit/math.h"


#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include <dlfcn.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace toonkit {

namespace {

// Blender's multilayer EXR reader takes the last dot-separated token of a
// channel name as its channel and gives up on the whole file when that token
// is longer than one letter ("id.object", "edges.0_sobel"). Such channels are
// stored with a ".V" channel token, as Blender names its own one-value passes
// (Depth.V); reading strips it again, so toonkit's names survive a round trip.
std::string exr_channel_name(const std::string& name) {
    const size_t dot = name.rfind('.');
    if (dot == std::string::npos || name.size() - dot - 1 <= 1) return name;
    return name + ".V";
}

std::string toonkit_channel_name(const std::string& name) {
    // Only names our writer extended: a layer, a multi-letter pass, then ".V".
    if (name.size() > 2 && name.compare(name.size() - 2, 2, ".V") == 0) {
        const std::string base = name.substr(0, name.size() - 2);
        if (base.find('.') != std::string::npos && exr_channel_name(base) == name) return base;
    }
    return name;
}

std::string lower_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

// A name no other writer (thread or process) picks, in the destination's
// folder so the rename stays on one file system; the extension is kept
// because OpenImageIO chooses the format by it.
std::string temporary_sibling(const std::string& path) {
    static std::atomic<unsigned> counter{0};
    const fs::path p(path);
    std::string name(1, '.');
    name += p.stem().string();
    name += ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
    name += p.extension().string();
    return (p.parent_path() / name).string();
}

// Runs `write` on a temporary path, then renames it onto `path`; the
// temporary is removed whatever fails.
void write_atomically(const std::string& path, const std::function<void(const std::string&)>& write) {
    const std::string tmp = temporary_sibling(path);
    try {
        write(tmp);
        std::error_code ec;
        fs::rename(tmp, path, ec);
        if (ec) throw Error(located(path, "", "cannot move the finished file into place: " + ec.message()));
    } catch (...) {
        std::error_code ignored;
        fs::remove(tmp, ignored);
        throw;
    }
}

// The OpenImageIO module (modules.h).
const oiio_module::Functions& oiio() {
    // RTLD_LAZY: OpenImageIO's libraries bind their functions on first call,
    // as they do when an executable links them; RTLD_NOW would bind all of them.
    return load_module<oiio_module::Functions>("toonkit_oiio.so", "toonkit_oiio_module", "OpenImageIO", RTLD_LAZY,
                                               oiio_module::kVersion);
}

// Float planes to an EXR through the OpenEXR module (exr_module.h).
void write_openexr(const std::string& path, const std::string& tmp, int width, int height,
                   const std::vector<exr_module::Channel>& channels) {
    const auto& exr = load_module<exr_module::Functions>("toonkit_exr.so", "toonkit_exr_module", "OpenEXR", RTLD_LAZY,
                                                         exr_module::kVersion);
    std::string error;
    if (!exr.write(tmp, width, height, channels, error)) throw Error(located(path, "", "cannot write: " + error));
}

float clamp01(float v) { return v > 0.0f ? std::min(v, 1.0f) : 0.0f; }

// Colour is display-encoded (sRGB), or a signed value v stored as
// 0.5 + 0.5 v; alpha is a coverage, never encoded. Every code is
// lround(value * max); 8-bit sRGB colour takes it from Srgb8Table, which
// gives the same code without a powf, and a pixel equal to the one before it
// (most of a cel-shaded frame: the background, flat bands) takes that one's
// codes. The codes go into pixel storage from the pool (pixel_pool.h): a
// fresh buffer of a frame's size costs its page faults at every write.
struct Codes {
    std::shared_ptr<PixelStorage> storage;  // floats holding the codes' bytes
    const void* data() const { return storage->data(); }
};

template <typename T>
Codes quantize(const ImageRGBA& image, int channels, bool signed_values) {
    const double scale = double(std::numeric_limits<T>::max());
    // lround(x) for x in [0, max]: x + 0.5 is exact in a double, so truncation rounds half up alike.
    const auto code = [scale](float v) { return T(double(v) * scale + 0.5); };
    const size_t n = size_t(image.width()) * image.height();
    const size_t bytes = n * size_t(channels) * sizeof(T);
    Codes codes{reusable_storage((bytes + sizeof(float) - 1) / sizeof(float))};
    T* out = reinterpret_cast<T*>(codes.storage->data());
    const float* src = image.data();
    // In parallel over runs of pixels: on a 640x480 frame this was a third of
    // the PNG write, on the critical path of a one-frame command.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t>& r) {
        if constexpr (sizeof(T) == 1) {
            if (!signed_values) {
                const Srgb8Table& srgb8 = Srgb8Table::get();
                const float* last = nullptr;  // the pixel whose codes are at out + (p - 1) * channels
                for (size_t p = r.begin(); p != r.end(); ++p) {
                    const float* px = src + p * 4;
                    T* o = out + p * size_t(channels);
                    if (last && std::memcmp(px, last, 4 * sizeof(float)) == 0) {
                        for (int c = 0; c < channels; ++c) o[c] = o[c - channels];
                        continue;
                    }
                    for (int c = 0; c < 3; ++c) o[c] = srgb8(px[c]);
                    if (channels == 4) o[3] = code(clamp01(px[3]));
                    last = px;
                }
                return;
            }
        }
        for (size_t p = r.begin(); p != r.end(); ++p) {
            for (int c = 0; c < channels; ++c) {
                const float v = src[p * 4 + c];
                out[p * size_t(channels) + size_t(c)] =
                    code(c == 3 ? clamp01(v) : signed_values ? clamp01(0.5f + 0.5f * v) : linear_to_srgb(v));
            }
        }
    });
    return codes;
}

// A path as a comparison key: canonical as far as it exists.
fs::path comparable(const std::string& path) {
    std::error_code ec;
    fs::path p = fs::weakly_canonical(path, ec);
    return ec ? fs::absolute(path).lexically_normal() : p;
}

// How an integer file's colour channels are encoded, from what OpenImageIO
// found in it: a PNG's gAMA chunk becomes oiio:ColorSpace "linear" (gamma 1,
// what POV-Ray writes with File_Gamma=1.0) or "GammaG" with oiio:Gamma G
// (stored = linear^(1/G)); an sRGB chunk, or nothing, is sRGB, the display
// files' default (docs/design.md).
struct Transfer {
    enum class Kind { Linear, Power, Srgb } kind = Kind::Srgb;
    float gamma = 1.0f;
};

bool iequals(const std::string& a, const std::string& b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](unsigned char x, unsigned char y) {
               return std::tolower(x) == std::tolower(y);
           });
}

Transfer integer_transfer(const std::string& space, float gamma) {
    if (iequals(space, "linear")) return {Transfer::Kind::Linear, 1.0f};
    if (space.size() >= 5 && iequals(space.substr(0, 5), "Gamma") && gamma > 0.0f)
        return gamma == 1.0f ? Transfer{Transfer::Kind::Linear, 1.0f} : Transfer{Transfer::Kind::Power, gamma};
    return {};
}

float decode(float v, const Transfer& t) {
    switch (t.kind) {
        case Transfer::Kind::Linear: return v;
        case Transfer::Kind::Power: return std::pow(v, t.gamma);
        case Transfer::Kind::Srgb: break;
    }
    return srgb_to_linear(v);
}

}  // namespace

std::string write_options_problem(const WriteOptions& options, const WriteOptionNames& names) {
    if (options.bits != 8 && options.bits != 16) return names.bits + ": " + std::to_string(options.bits) + " must be 8 or 16";
    if (options.png_compression < 0 || options.png_compression > 9)
        return names.png_compression + ": " + std::to_string(options.png_compression) + " must be in 0..9";
    if (options.jpeg_quality < 1 || options.jpeg_quality > 100)
        return names.jpeg_quality + ": " + std::to_string(options.jpeg_quality) + " must be in 1..100";
    return "";
}

std::string image_extension_problem(const std::string& path) {
    const std::string ext = lower_extension(path);
    for (const char* known : {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".exr"})
        if (ext == known) return "";
    return "unknown image extension '" + ext + "' (use .png, .tif, .tiff, .jpg, .jpeg or .exr)";
}

void write_image(const std::string& path, const ImageRGBA& image, const WriteOptions& options) {
    if (image.empty()) throw Error(located(path, "", "nothing to write: the image is empty"));
    const std::string ext = lower_extension(path);
    const bool png = ext == ".png", tiff = ext == ".tif" || ext == ".tiff", jpeg = ext == ".jpg" || ext == ".jpeg";
    const bool exr = ext == ".exr";
    if (const std::string problem = image_extension_problem(path); !problem.empty())
        throw Error(located(path, "", problem));
    if (exr) {
        const size_t x_stride = 4 * sizeof(float), y_stride = x_stride * size_t(image.width());
        std::vector<exr_module::Channel> channels;
        for (int c = 0; c < 4; ++c) channels.push_back({std::string(1, "RGBA"[c]), image.data() + c, x_stride, y_stride});
        write_atomically(path, [&](const std::string& tmp) {
            write_openexr(path, tmp, image.width(), image.height(), channels);
        });
        return;
    }
    if (options.signed_values && !png)
        throw Error(located(path, "", "a signed image (a normal map) is written to .png (0.5 + 0.5 v, linear) or .exr "
                                      "(as it is), not to '" + ext + "'"));
    WriteOptions checked = options;
    if (jpeg) checked.bits = 8;  // a JPEG has 8 bits whatever `bits` asks for
    if (const std::string problem = write_options_problem(checked); !problem.empty())
        throw Error(located(path, "", problem));
    const int bits = checked.bits;
    const int channels = jpeg ? 3 : 4;
    const auto with_codes = [&](const std::string& tmp, const auto& write_codes) {
        const Codes codes = bits == 8 ? quantize<uint8_t>(image, channels, options.signed_values)
                                      : quantize<uint16_t>(image, channels, options.signed_values);
        std::string error;
        if (!write_codes(tmp, codes.data(), error)) throw Error(located(path, "", "cannot write: " + error));
    };
    if (png) {
        png::Image out;
        out.width = image.width();
        out.height = image.height();
        out.channels = channels;
        out.sixteen_bit = bits == 16;
        out.linear = options.signed_values;
        out.compression = options.png_compression;
        // Display frames are flat bands: unfiltered rows are faster and
        // smaller (png_writer.h); 16-bit and signed images keep libpng's choice.
        out.unfiltered = bits == 8 && !options.signed_values;
        write_atomically(path, [&](const std::string& tmp) {
            with_codes(tmp, [&](const std::string& file, const void* pixels, std::string& error) {
                out.pixels = pixels;
                return png::write(file, out, error);
            });
        });
        return;
    }
    oiio_module::DisplayImage out;
    out.width = image.width();
    out.height = image.height();
    out.channels = channels;
    out.sixteen_bit = bits == 16;
    out.color_space = "sRGB";
    // Our alpha is straight: OpenImageIO must not divide the colour by it.
    out.unassociated_alpha = out.channels == 4;
    if (jpeg) out.jpeg_quality = options.jpeg_quality;
    out.zip_compression = tiff;
    const oiio_module::Functions& library = oiio();
    write_atomically(path, [&](const std::string& tmp) {
        with_codes(tmp, [&](const std::string& file, const void* pixels, std::string& error) {
            out.pixels = pixels;
            return library.write_display(file, out, error);
        });
    });
}

void write_exr(const std::string& path, const std::vector<std::pair<std::string, const Plane*>>& channels) {
    if (channels.empty()) throw Error(located(path, "", "no channels to write"));
    const int w = channels[0].second->width(), h = channels[0].second->height();
    std::set<std::string> seen;
    for (const auto& [name, plane] : channels) {
        if (!plane || plane->empty()) throw Error(located(path, "channel '" + name + "'", "is empty"));
        if (plane->width() != w || plane->height() != h)
            throw Error(located(path, "channel '" + name + "'",
                                "is " + std::to_string(plane->width()) + "x" + std::to_string(plane->height()) +
                                    ", the others " + std::to_string(w) + "x" + std::to_string(h)));
        if (!seen.insert(name).second) throw Error(located(path, "channel '" + name + "'", "appears twice"));
    }
    std::vector<exr_module::Channel> slices;
    for (const auto& [name, plane] : channels)
        slices.push_back({exr_channel_name(name), plane->data(), sizeof(float), sizeof(float) * size_t(w)});
    write_atomically(path, [&](const std::string& tmp) { write_openexr(path, tmp, w, h, slices); });
}

std::map<std::string, Plane> read_image_planes(const std::string& path) {
    oiio_module::ReadImage in;
    std::string error;
    if (!oiio().read(path, in, error)) throw Error(located(path, "", "cannot read: " + error));
    const int w = in.width, h = in.height, n = in.channels;
    // Integer display files hold encoded colour (sRGB unless the file says
    // otherwise); float files are linear.
    const Transfer transfer = integer_transfer(in.color_space, in.gamma);
    std::map<std::string, Plane> planes;
    for (int c = 0; c < n; ++c) {
        std::string name = toonkit_channel_name(in.channel_names[size_t(c)]);
        if (name.empty()) name = "channel" + std::to_string(c);
        if (planes.count(name)) throw Error(located(path, "channel '" + name + "'", "appears twice"));
        const bool alpha = c == in.alpha_channel || name == "A";
        Plane plane(w, h);
        float* dst = plane.data();
        for (size_t p = 0, count = size_t(w) * h; p < count; ++p) {
            const float v = in.pixels[p * n + c];
            dst[p] = in.integer_display && !alpha ? decode(v, transfer) : v;
        }
        planes.emplace(name, std::move(plane));
    }
    return planes;
}

ImageRGBA read_image_rgba(const std::string& path) {
    const std::map<std::string, Plane> planes = read_image_planes(path);
    const Plane* rgb[3] = {nullptr, nullptr, nullptr};
    if (planes.count("R") && planes.count("G") && planes.count("B")) {
        rgb[0] = &planes.at("R");
        rgb[1] = &planes.at("G");
        rgb[2] = &planes.at("B");
    } else {
        // Grey: OpenImageIO names it Y; an EXR of one other channel reads as grey too.
        const Plane* grey = planes.count("Y") ? &planes.at("Y") : nullptr;
        if (!grey) {
            for (const auto& [name, plane] : planes)
                if (name != "A") {
                    if (grey) throw Error(located(path, "", "no R G B channels and more than one other channel"));
                    grey = &plane;
                }
        }
        if (!grey) throw Error(located(path, "", "no colour channel"));
        rgb[0] = rgb[1] = rgb[2] = grey;
    }
    const Plane* alpha = planes.count("A") ? &planes.at("A") : nullptr;
    ImageRGBA image(rgb[0]->width(), rgb[0]->height());
    float* dst = image.data();
    for (size_t p = 0, n = rgb[0]->size(); p < n; ++p) {
        for (int c = 0; c < 3; ++c) dst[p * 4 + c] = rgb[c]->data()[p];
        dst[p * 4 + 3] = alpha ? alpha->data()[p] : 1.0f;
    }
    return image;
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
    write_atomically(path, [&](const std::string& tmp) {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw Error(located(path, "", "cannot open for writing"));
        out.write(bytes.data(), std::streamsize(bytes.size()));
        out.close();
        if (!out) throw Error(located(path, "", "write failed"));
    });
}

void refuse_overwriting_inputs(const std::string& output, const std::vector<std::string>& inputs) {
    for (const std::string& input : inputs) {
        std::error_code ec;
        bool same;
        if (fs::exists(output, ec) && fs::exists(input, ec)) {
            same = fs::equivalent(output, input, ec);  // hard links and symlinks too
        } else {
            same = comparable(output) == comparable(input);
        }
        if (same) throw Error(located(output, "", "refusing to overwrite the input file '" + input + "'"));
    }
}

}  // namespace toonkit
