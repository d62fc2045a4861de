// The renderer's camera: image size, a right-handed look-at view (up +Y) and a perspective
// projection, as plain functions in double so that tests can rasterise under the very camera the
// renderer uses.
//
// Conventions (the `vqm render` contract):
// - World space is the model's scene space (glTF: metres, right-handed, +Y up).
// - The view is glm::lookAtRH(eye, target, +Y): the camera looks down its -Z axis.
// - The projection maps view space to Vulkan clip space: x to the right, y DOWN (clip y = -1 is
//   image row 0, the top row), depth z/w in [0, 1] from the near plane to the far plane.
// - A point's pixel position is x = (ndc.x + 1) / 2 * width, y = (ndc.y + 1) / 2 * height;
//   pixel (i, j) (column i, row j, row 0 at the top) has its centre at (i + 0.5, j + 0.5).
// - The vertical field of view is CameraOptions::fovDegrees; the horizontal one follows from the
//   aspect ratio width / height (square pixels).
//
// Framing (no explicit view): the drawn vertices' axis-aligned bounding box [lo, hi] has centre
// c = (lo + hi) / 2 and bounding sphere radius r = |hi - lo| / 2. With the half angles
// a = fov / 2 (vertical) and b = atan(tan(a) * width / height) (horizontal), the eye is
// eye = c + (0, 0, d) with d = r / sin(min(a, b)), the distance at which the sphere touches the
// tighter pair of frustum planes; the target is c. An empty or one-point box (r = 0) is framed
// with r = 1.
//
// Depth range (explicit view or framed): with s = dot(c - eye, forward) the sphere's distance
// along the view axis, far = 1.01 (s + r) and near = max(0.99 (s - r), 1e-4 far); when s + r
// <= 0 (all behind the eye) far = 1 and near = 1e-4. Everything inside the sphere and in front
// of the eye then lies between the planes, unclipped.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::render {

struct ImageSize {
    std::uint32_t width = 512;
    std::uint32_t height = 512;
};

// An explicit view: eye and target in scene space (up is +Y).
struct View {
    Vec3<double> eye{0.0, 0.0, 1.0};
    Vec3<double> target{0.0, 0.0, 0.0};
};

// Limits of validate(): each image side in [1, kMaxImageSide].
inline constexpr std::uint32_t kMaxImageSide = 16384;

struct CameraOptions {
    ImageSize size;
    std::optional<View> view;  // empty: frame the bounding box of what is drawn
    double fovDegrees = 40.0;  // vertical field of view

    // Fails with Errc::invalid_argument when a side is 0 or above kMaxImageSide, the fov is not
    // finite or not in (0, 180) degrees, the eye or target is not finite, or the eye equals the
    // target or looks straight up or down (forward parallel to +Y: no look-at basis). The message
    // names the option (--size, --fov, --view).
    Status validate() const;
};

// An axis-aligned box; empty when lo > hi in any axis (Bounds{} is empty).
struct Bounds {
    Vec3<double> lo{1.0};
    Vec3<double> hi{-1.0};
    bool empty() const noexcept { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
    void add(const Vec3<double>& p);
};
// The box of `points` (empty for no points). Non-finite points are skipped.
Bounds boundsOf(std::span<const glm::vec3> points);

struct Camera {
    ImageSize size;
    Vec3<double> eye{0.0};
    Vec3<double> target{0.0};
    double fovDegrees = 40.0;
    double near = 0.1, far = 100.0;
    Mat4<double> view{1.0};        // world -> view (glm::lookAtRH)
    Mat4<double> projection{1.0};  // view -> Vulkan clip space (y down, z in [0, 1])
    Mat4<double> viewProjection() const { return projection * view; }
    // The direction the camera looks in, unit length.
    Vec3<double> forward() const;
};

// The camera of `options` for a scene whose drawn vertices lie in `drawn`: the explicit view, or
// the framing above. Errors: those of options.validate().
Result<Camera> makeCamera(const CameraOptions& options, const Bounds& drawn);

// The look-at matrix (right-handed, up +Y) and the perspective projection (vertical fov in
// degrees, aspect = width / height, Vulkan clip space with y down and depth [0, 1]) that
// makeCamera uses. Need: eye != target, not looking along +-Y; 0 < fov < 180; 0 < near < far.
Mat4<double> lookAt(const Vec3<double>& eye, const Vec3<double>& target);
Mat4<double> perspective(double fovDegrees, double aspect, double near, double far);

// Where `p` lands: pixel x, pixel y (row 0 at the top), depth z/w, and the clip w (w <= 0: at or
// behind the eye, x, y and depth meaningless).
struct Projected {
    double x = 0.0, y = 0.0, depth = 0.0, w = 0.0;
};
Projected project(const Camera& camera, const Vec3<double>& p);

}  // namespace vqm::render
