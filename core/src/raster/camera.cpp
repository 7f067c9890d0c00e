// camera.cpp: CameraProjection and the camera's validation (toonkit/camera.h).
#include "toonkit/camera.h"

#include "toonkit/error.h"

#include <cmath>

namespace toonkit {

namespace {

// glTF's camera matrices (column-major: m[column][row]).
Mat4 gltf_projection_matrix(const Camera& camera, float aspect) {
    Mat4 m(0.0f);
    const float n = camera.znear, f = camera.zfar;
    if (camera.type == Camera::Type::Perspective) {
        const float t = std::tan(0.5f * camera.yfov);
        m[0][0] = 1.0f / (aspect * t);
        m[1][1] = 1.0f / t;
        m[2][3] = -1.0f;
        if (f > 0.0f) {
            m[2][2] = (f + n) / (n - f);
            m[3][2] = 2.0f * f * n / (n - f);
        } else {
            m[2][2] = -1.0f;
            m[3][2] = -2.0f * n;
        }
    } else {
        // glTF requires zfar for orthographic cameras; without one, a far
        // plane a million units beyond the near one keeps z_ndc usable.
        const float far = f > 0.0f ? f : n + 1.0e6f;
        m[0][0] = 1.0f / (aspect * camera.ymag);
        m[1][1] = 1.0f / camera.ymag;
        m[2][2] = 2.0f / (n - far);
        m[3][2] = (far + n) / (n - far);
        m[3][3] = 1.0f;
    }
    return m;
}

}  // namespace

void check_camera(const Camera& camera, const std::string& source) {
    const std::string place = "camera '" + camera.name + "'";
    if (camera.type == Camera::Type::Perspective) {
        if (!(camera.yfov > 0.0f && camera.yfov < 3.14159f))
            throw Error(located(source, place, "yfov must be in (0, pi), got " + std::to_string(camera.yfov)));
        if (!(camera.znear > 0.0f) || !std::isfinite(camera.znear))
            throw Error(located(source, place, "znear must be positive, got " + std::to_string(camera.znear)));
    } else {
        if (!(camera.ymag > 0.0f) || !std::isfinite(camera.ymag))
            throw Error(located(source, place, "ymag must be positive, got " + std::to_string(camera.ymag)));
        if (!(camera.znear >= 0.0f) || !std::isfinite(camera.znear))
            throw Error(located(source, place, "znear must not be negative, got " + std::to_string(camera.znear)));
    }
    if (!(camera.zfar == 0.0f || camera.zfar > camera.znear) || !std::isfinite(camera.zfar))
        throw Error(located(source, place, "zfar must be 0 (infinite) or beyond znear, got " +
                                               std::to_string(camera.zfar)));
    if (!std::isfinite(glm::determinant(camera.camera_to_world)) || glm::determinant(camera.camera_to_world) == 0.0f)
        throw Error(located(source, place, "camera transform is singular"));
}

CameraProjection::CameraProjection(const Camera& camera, int width, int height)
    : m_perspective(camera.type == Camera::Type::Perspective), m_width(width), m_height(height), m_znear(camera.znear),
      m_zfar(camera.zfar), m_matrix(gltf_projection_matrix(camera, float(width) / float(height))),
      m_world_to_camera(glm::inverse(DMat4(camera.camera_to_world))), m_camera_to_world(DMat4(camera.camera_to_world)),
      // Normals are covectors: the inverse transpose of world_to_camera's
      // upper 3x3 is the transpose of camera_to_world's.
      m_camera_normal(glm::transpose(glm::mat3(camera.camera_to_world))), m_eye(camera.position()) {
    const double aspect = double(width) / double(height);
    if (m_perspective) {
        const double t = std::tan(0.5 * double(camera.yfov));
        m_sx = 1.0 / (aspect * t);
        m_sy = 1.0 / t;
    } else {
        m_sx = 1.0 / (aspect * double(camera.ymag));
        m_sy = 1.0 / double(camera.ymag);
        m_view_axis = glm::normalize(Vec3(camera.camera_to_world[2]));
    }
    m_matrix_sx = m_matrix[0][0];
    m_matrix_sy = m_matrix[1][1];
}

}  // namespace toonkit
