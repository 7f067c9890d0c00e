// png_writer.cpp: PNG through libpng (png_writer.h says why not OpenImageIO).
#include "io/png_writer.h"

#include <png.h>

#include <bit>
#include <cerrno>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

namespace toonkit::png {
namespace {

// libpng reports errors by calling this, then expects it not to return: it
// longjmps back to write_rows' setjmp, after keeping the message.
struct ErrorSink {
    char message[256] = {};
};

[[noreturn]] void on_error(png_structp png, png_const_charp message) {
    auto* sink = static_cast<ErrorSink*>(png_get_error_ptr(png));
    std::snprintf(sink->message, sizeof sink->message, "%s", message ? message : "libpng error");
    png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}  // nothing a writer can act on

// The libpng calls, between a setjmp and the longjmp of any error. Only
// plain data lives in this frame (no destructors are skipped by the jump);
// `rows` is filled by the caller.
bool write_rows(std::FILE* file, const Image& image, png_bytep* rows, ErrorSink& sink) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_error, on_warning);
    if (!png) {
        std::snprintf(sink.message, sizeof sink.message, "libpng could not allocate its writer");
        return false;
    }
    png_infop info = png_create_info_struct(png);
    if (!info || setjmp(png_jmpbuf(png))) {
        if (!info) std::snprintf(sink.message, sizeof sink.message, "libpng could not allocate its writer");
        png_destroy_write_struct(&png, info ? &info : nullptr);
        return false;
    }
    png_init_io(png, file);
    png_set_compression_level(png, image.compression);
    if (image.unfiltered) png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
    png_set_IHDR(png, info, png_uint_32(image.width), png_uint_32(image.height), image.sixteen_bit ? 16 : 8,
                 image.channels == 4 ? PNG_COLOR_TYPE_RGB_ALPHA : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (image.linear) png_set_gAMA(png, info, 1.0);
    else png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_ABSOLUTE);
    png_write_info(png, info);
    // PNG stores 16-bit samples big-endian; ours are in the machine's order.
    if (image.sixteen_bit && std::endian::native == std::endian::little) png_set_swap(png);
    png_write_image(png, rows);
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

}  // namespace

bool write(const std::string& path, const Image& image, std::string& error) {
    if (image.width <= 0 || image.height <= 0 || (image.channels != 3 && image.channels != 4) || !image.pixels) {
        error = "no pixels to write";
        return false;
    }
    const size_t row_bytes = size_t(image.width) * size_t(image.channels) * (image.sixteen_bit ? 2 : 1);
    std::vector<png_bytep> rows(size_t(image.height));
    for (size_t y = 0; y < rows.size(); ++y)
        rows[y] = const_cast<png_bytep>(static_cast<const png_byte*>(image.pixels) + y * row_bytes);
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) {
        error = std::strerror(errno);
        return false;
    }
    ErrorSink sink;
    const bool written = write_rows(file, image, rows.data(), sink);
    // A full disk can show only when the buffered bytes are flushed.
    int system_error = 0;
    if (std::fflush(file) != 0 || std::ferror(file)) system_error = errno ? errno : EIO;
    if (std::fclose(file) != 0 && !system_error) system_error = errno ? errno : EIO;
    if (!written) error = sink.message;
    else if (system_error) error = std::strerror(system_error);
    return written && !system_error;
}

}  // namespace toonkit::png
