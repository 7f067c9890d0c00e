// toonkit/image.h: the two buffers everything exchanges.
//
// Convention for every image operation in toonkit (stated once, here):
//   - pixel (x, y) has x to the right and y downwards, (0, 0) the top-left;
//   - a Plane is one float channel, row-major, `width * height` values;
//   - an ImageRGBA is interleaved linear RGBA float, row-major;
//   - a Rect is half-open: [x0, x1) x [y0, y1).
// Buffers own their storage through a shared_ptr so that Python can hold numpy
// views of them without a copy (the view keeps the storage alive).
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

namespace toonkit {

// Allocator of pixel buffers. A 1920x1080 G-buffer is some fifteen 8 MB
// planes made anew each frame; in 4 KiB pages their first touch costs a page
// fault per page, which on a virtual machine took most of a frame (0.8 s of
// page faults against 15 ms of memset, measured here). Buffers of 2 MiB or more
// are therefore aligned to 2 MiB and marked for transparent huge pages.
template <typename T>
struct PixelAllocator {
    using value_type = T;
    static constexpr size_t kHugePage = size_t(2) << 20;

    PixelAllocator() = default;
    template <typename U>
    PixelAllocator(const PixelAllocator<U>&) {}

    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < kHugePage) {
            if (void* p = std::malloc(bytes ? bytes : 1)) return static_cast<T*>(p);
            throw std::bad_alloc();
        }
        const size_t rounded = (bytes + kHugePage - 1) & ~(kHugePage - 1);
        void* p = std::aligned_alloc(kHugePage, rounded);
        if (!p) throw std::bad_alloc();
        madvise(p, rounded, MADV_HUGEPAGE);  // a hint: without huge pages it still works
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t) { std::free(p); }
    template <typename U>
    bool operator==(const PixelAllocator<U>&) const { return true; }
    template <typename U>
    bool operator!=(const PixelAllocator<U>&) const { return false; }
};

// The storage every Plane and ImageRGBA owns (and Python views keep alive).
using PixelStorage = std::vector<float, PixelAllocator<float>>;

struct Rect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    int width() const { return x1 - x0; }
    int height() const { return y1 - y0; }
    bool empty() const { return x1 <= x0 || y1 <= y0; }
};

class Plane {
public:
    Plane() = default;
    Plane(int width, int height, float fill = 0.0f)
        : m_width(width), m_height(height),
          m_data(std::make_shared<PixelStorage>(size_t(width) * size_t(height), fill)) {}
    // A view of `storage`, which holds at least width * height values (shared,
    // not copied).
    Plane(int width, int height, std::shared_ptr<PixelStorage> storage)
        : m_width(width), m_height(height), m_data(std::move(storage)) {}

    int width() const { return m_width; }
    int height() const { return m_height; }
    size_t size() const { return size_t(m_width) * size_t(m_height); }
    bool empty() const { return !m_data || m_data->empty(); }

    float* data() { return m_data->data(); }
    const float* data() const { return m_data->data(); }
    float* row(int y) { return data() + size_t(y) * m_width; }
    const float* row(int y) const { return data() + size_t(y) * m_width; }
    float& at(int x, int y) { return data()[size_t(y) * m_width + x]; }
    float at(int x, int y) const { return data()[size_t(y) * m_width + x]; }
    // Clamped read: the image border is extended, so filters see no false
    // step along the frame.
    float clamped(int x, int y) const {
        x = x < 0 ? 0 : (x >= m_width ? m_width - 1 : x);
        y = y < 0 ? 0 : (y >= m_height ? m_height - 1 : y);
        return at(x, y);
    }
    std::shared_ptr<PixelStorage> storage() const { return m_data; }

private:
    int m_width = 0, m_height = 0;
    std::shared_ptr<PixelStorage> m_data;
};

class ImageRGBA {
public:
    ImageRGBA() = default;
    ImageRGBA(int width, int height)
        : m_width(width), m_height(height),
          m_data(std::make_shared<PixelStorage>(size_t(width) * size_t(height) * 4, 0.0f)) {}
    // A view of `storage`, which holds width * height * 4 values (shared, not copied).
    ImageRGBA(int width, int height, std::shared_ptr<PixelStorage> storage)
        : m_width(width), m_height(height), m_data(std::move(storage)) {}

    int width() const { return m_width; }
    int height() const { return m_height; }
    bool empty() const { return !m_data || m_data->empty(); }
    float* data() { return m_data->data(); }
    const float* data() const { return m_data->data(); }
    float* pixel(int x, int y) { return data() + (size_t(y) * m_width + x) * 4; }
    const float* pixel(int x, int y) const { return data() + (size_t(y) * m_width + x) * 4; }
    std::shared_ptr<PixelStorage> storage() const { return m_data; }

private:
    int m_width = 0, m_height = 0;
    std::shared_ptr<PixelStorage> m_data;
};

}  // namespace toonkit
