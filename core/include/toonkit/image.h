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

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <utility>
#include <vector>

namespace toonkit {

// Below this a buffer's pages are few enough to fault in one by one.
inline constexpr size_t kPrefaultFromBytes = size_t(64) << 10;

// Faults in, writable, the whole pages inside [p, p + bytes) in one call,
// instead of one page fault per 4 KiB page at first touch (PixelAllocator
// says why that matters). A hint: a kernel without MADV_POPULATE_WRITE
// (before Linux 5.14) ignores it. Out of line, so that this header (which
// plugins include) does not bring in <sys/mman.h>.
void prefault_pages(void* p, size_t bytes);

// Marks for transparent huge pages the whole 2 MiB pages inside
// [p, p + bytes), before they are touched: for storage that cannot come from
// allocate_large_buffer (a std::vector another library fills), so that most
// of it is faulted in 2 MiB at a time. A hint, like prefault_pages.
void advise_huge_pages(void* p, size_t bytes);

// v.reserve(n), with the new storage's pages faulted in by one call when it
// is large: for arrays of a mesh's size, written once (loaders, normals).
template <typename T, typename A>
void reserve_prefaulted(std::vector<T, A>& v, size_t n) {
    v.reserve(n);
    if (v.capacity() * sizeof(T) >= kPrefaultFromBytes) prefault_pages(v.data(), v.capacity() * sizeof(T));
}

// From this size on, buffers (pixel planes, a mesh's arrays) come from
// allocate_large_buffer; below it, from malloc.
inline constexpr size_t kLargeBufferFromBytes = size_t(64) << 10;

// Buffers of kLargeBufferFromBytes or more (pixel planes, a mesh's working
// arrays): from one region of address space on transparent huge pages,
// first fit in 64 KiB granules, so that they pack and memory given back is
// reused already faulted in (core/src/memory/large_buffers.h says why: first
// touches of fresh pages can cost more than a frame's own passes). Never
// null: throws std::bad_alloc. Where the region has no room, the C library's.
void* allocate_large_buffer(size_t bytes);
// Gives back what allocate_large_buffer(bytes) returned.
void free_large_buffer(void* p, size_t bytes) noexcept;

// Allocator of pixel buffers and of the arrays of a mesh's size. A 1920x1080
// G-buffer is some fifteen 8 MB planes; their first touch costs a page fault
// per 4 KiB page, far fewer in 2 MiB pages. So anything from
// kLargeBufferFromBytes comes from allocate_large_buffer, on huge pages;
// smaller ones from malloc.
template <typename T>
struct PixelAllocator {
    using value_type = T;

    PixelAllocator() = default;
    template <typename U>
    PixelAllocator(const PixelAllocator<U>&) {}

    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes >= kLargeBufferFromBytes) return static_cast<T*>(allocate_large_buffer(bytes));
        void* p = std::malloc(bytes ? bytes : 1);
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) {
        if (n * sizeof(T) >= kLargeBufferFromBytes)
            free_large_buffer(p, n * sizeof(T));
        else
            std::free(p);
    }
    template <typename U>
    bool operator==(const PixelAllocator<U>&) const { return true; }
    template <typename U>
    bool operator!=(const PixelAllocator<U>&) const { return false; }
};

// A PixelAllocator whose vectors leave the values a size alone gives them
// uninitialised (`vector(n)`, `resize(n)`); `vector(n, value)` still fills.
// Pixel storage is written whole before it is read (the pixel pool's
// contract, pixel_pool.h), so zeroing it first would be a wasted pass over
// every new buffer.
template <typename T>
struct UninitializedPixelAllocator : PixelAllocator<T> {
    template <typename U>
    struct rebind {
        using other = UninitializedPixelAllocator<U>;
    };
    UninitializedPixelAllocator() = default;
    template <typename U>
    UninitializedPixelAllocator(const UninitializedPixelAllocator<U>&) {}

    template <typename U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;  // default-initialised: no value for a float
    }
    template <typename U, typename... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};

// The storage every Plane and ImageRGBA owns (and Python views keep alive).
using PixelStorage = std::vector<float, UninitializedPixelAllocator<float>>;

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
