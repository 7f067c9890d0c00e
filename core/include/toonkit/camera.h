// toonkit/camera.h: a camera's projection for one image size.
//
// The one camera model of the library: the rasterizer, the object-space line
// plugins and the shaders' unprojection all map through a CameraProjection,
// which holds what depends on the camera and the image size alone, computed
// once: world to camera space, camera to clip space, clip space to pixels
// (x right, y down, pixel centres at +0.5), a pixel and its view depth back to
// the world, the direction towards the eye, and glTF's projection matrix.
//
// Camera space looks down -z; the view depth of a point is -z there. Clip
// space here is (x, y, view depth, w): w is the view depth under a
// perspective camera and 1 under an orthographic one.
#pragma once

#include "toonkit/math.h"
#include "toonkit/scene.h"

#include <string>

namespace toonkit {

// Throws Error, located in `source` (the scene's), unless every projection
// of the camera is well defined: a field of view in (0, pi) or a positive
// ymag, znear positive (perspective) or not negative (orthographic), zfar 0
// (infinite) or beyond znear, an invertible camera transform.
void check_camera(const Camera& camera, const std::string& source);

class CameraProjection {
public:
    CameraProjection(const Camera& camera, int width, int height);

    bool perspective() const { return m_perspective; }
    double width() const { return m_width; }
    double height() const { return m_height; }
    double znear() const { return m_znear; }
    double zfar() const { return m_zfar; }  // 0: infinite
    // The scale from camera x, y to clip x, y, in double from the camera's
    // own parameters: what the rasterizer projects with. matrix()'s [0][0]
    // and [1][1] are the same scale rounded through float arithmetic.
    double scale_x() const { return m_sx; }
    double scale_y() const { return m_sy; }
    // glTF's projection matrix for the image's aspect (float(width) /
    // float(height)), column-major (m[column][row]), in float: camera space
    // to OpenGL clip space, whose z / w is the NDC depth.
    const Mat4& matrix() const { return m_matrix; }
    const DMat4& world_to_camera() const { return m_world_to_camera; }
    // World normals to camera-space normals (the inverse transpose of
    // world_to_camera's upper 3x3).
    const glm::mat3& camera_normal() const { return m_camera_normal; }

    DVec3 to_camera(const DVec3& world) const { return DVec3(m_world_to_camera * glm::dvec4(world, 1.0)); }
    // Camera-space point to (clip x, clip y, view depth, clip w).
    glm::dvec4 clip(const DVec3& c) const {
        const double depth = -c.z;
        return {m_sx * c.x, m_sy * c.y, depth, m_perspective ? depth : 1.0};
    }
    // Clip w of a camera-space point, as clip() gives it.
    double clip_w(const DVec3& c) const { return m_perspective ? -c.z : 1.0; }
    // Pixel position of a clip-space point, given 1 / p.w (one division: the
    // rasterizer's vertex pass runs this for every vertex).
    glm::dvec2 pixel(const glm::dvec4& p, double inv_w) const {
        return {(0.5 + 0.5 * p.x * inv_w) * m_width, (0.5 - 0.5 * p.y * inv_w) * m_height};
    }
    glm::dvec2 pixel(const glm::dvec4& p) const { return pixel(p, 1.0 / p.w); }
    // Pixel position of a camera-space point through matrix()'s (float)
    // scale, in the object lines' order of operations: it can differ from
    // pixel(clip(c)) in the last bits, and the object lines' polylines are
    // kept as they were.
    Vec2 pixel_through_matrix(const DVec3& c) const {
        const double w = clip_w(c);
        return Vec2(float((c.x * m_matrix_sx / w + 1.0) * 0.5 * m_width),
                    float((1.0 - c.y * m_matrix_sy / w) * 0.5 * m_height));
    }

    // World point seen at pixel position (px, py) at view depth z. Inline,
    // as eye_direction: shaders call both for every pixel from their plugins.
    Vec3 unproject(float px, float py, float z) const {
        const double nx = 2.0 * double(px) / m_width - 1.0, ny = 1.0 - 2.0 * double(py) / m_height;
        const double w = m_perspective ? double(z) : 1.0;
        const DVec3 c(nx * w / m_sx, ny * w / m_sy, -double(z));
        return Vec3(m_camera_to_world * glm::dvec4(c, 1.0));
    }
    // The unit direction from a world point towards the eye: towards the eye
    // point (perspective), along the view axis (orthographic). Perspective:
    // the pixel's ray runs through `world` and the eye point, so the world
    // point alone fixes the direction.
    Vec3 eye_direction(const Vec3& world) const { return m_perspective ? glm::normalize(m_eye - world) : m_view_axis; }

private:
    bool m_perspective = true;
    double m_width = 0, m_height = 0;
    double m_sx = 1, m_sy = 1;
    double m_matrix_sx = 1, m_matrix_sy = 1;  // m_matrix[0][0] and [1][1]
    double m_znear = 0, m_zfar = 0;
    Mat4 m_matrix{1.0f};
    DMat4 m_world_to_camera{1.0};
    DMat4 m_camera_to_world{1.0};
    glm::mat3 m_camera_normal{1.0f};
    Vec3 m_eye{0.0f};
    Vec3 m_view_axis{0.0f, 0.0f, 1.0f};  // orthographic: the unit direction towards the eye
};

}  // namespace toonkit
