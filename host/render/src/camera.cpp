#include "vqm/render/camera.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

namespace vqm::render {

namespace {

bool finite(const Vec3<double>& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

double radians(double degrees) {
    return degrees * std::numbers::pi / 180.0;
}

Status validateView(const View& v) {
    if (!finite(v.eye) || !finite(v.target))
        return makeError(Errc::invalid_argument, "--view: eye and target must be finite");
    const Vec3<double> f = v.target - v.eye;
    const double len = glm::length(f);
    if (!(len > 0.0)) return makeError(Errc::invalid_argument, "--view: the eye equals the target");
    // A forward within ~1e-9 rad of +-Y leaves no stable right vector for the up +Y basis.
    if (std::hypot(f.x, f.z) <= 1e-9 * len)
        return makeError(Errc::invalid_argument,
                         "--view: the view direction is vertical (parallel to the +Y up axis)");
    return {};
}

}  // namespace

Status CameraOptions::validate() const {
    for (std::uint32_t side : {size.width, size.height})
        if (side == 0 || side > kMaxImageSide)
            return makeError(Errc::invalid_argument, "--size: each side must be between 1 and " +
                                                         std::to_string(kMaxImageSide) + " pixels");
    if (!std::isfinite(fovDegrees) || !(fovDegrees > 0.0) || !(fovDegrees < 180.0))
        return makeError(Errc::invalid_argument,
                         "--fov: the vertical field of view must be above 0 and below 180 degrees");
    if (view) return validateView(*view);
    return {};
}

void Bounds::add(const Vec3<double>& p) {
    if (empty()) {
        lo = hi = p;
        return;
    }
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
}

Bounds boundsOf(std::span<const glm::vec3> points) {
    Bounds b;
    for (const auto& p : points)
        if (finite(Vec3<double>(p))) b.add(Vec3<double>(p));
    return b;
}

Vec3<double> Camera::forward() const {
    return glm::normalize(target - eye);
}

Mat4<double> lookAt(const Vec3<double>& eye, const Vec3<double>& target) {
    return glm::lookAtRH(eye, target, Vec3<double>(0.0, 1.0, 0.0));
}

Mat4<double> perspective(double fovDegrees, double aspect, double near, double far) {
    Mat4<double> p = glm::perspectiveRH_ZO(radians(fovDegrees), aspect, near, far);
    p[1][1] = -p[1][1];  // Vulkan's clip y points down: +Y up lands at row 0
    return p;
}

Result<Camera> makeCamera(const CameraOptions& options, const Bounds& drawn) {
    if (auto s = options.validate(); !s) return s.error();
    Camera c;
    c.size = options.size;
    c.fovDegrees = options.fovDegrees;
    const double aspect = double(c.size.width) / double(c.size.height);
    const Vec3<double> centre = drawn.empty() ? Vec3<double>(0.0) : (drawn.lo + drawn.hi) * 0.5;
    double r = drawn.empty() ? 0.0 : glm::length(drawn.hi - drawn.lo) * 0.5;
    if (!(r > 0.0)) r = 1.0;
    if (options.view) {
        c.eye = options.view->eye;
        c.target = options.view->target;
    } else {
        const double a = radians(options.fovDegrees) / 2.0;
        const double b = std::atan(std::tan(a) * aspect);
        c.eye = centre + Vec3<double>(0.0, 0.0, r / std::sin(std::min(a, b)));
        c.target = centre;
    }
    const double s = glm::dot(centre - c.eye, c.forward());
    if (s + r > 0.0) {
        c.far = 1.01 * (s + r);
        c.near = std::max(0.99 * (s - r), 1e-4 * c.far);
    } else {
        c.far = 1.0;
        c.near = 1e-4;
    }
    c.view = lookAt(c.eye, c.target);
    c.projection = perspective(c.fovDegrees, aspect, c.near, c.far);
    return c;
}

Projected project(const Camera& camera, const Vec3<double>& p) {
    const glm::dvec4 clip = camera.viewProjection() * glm::dvec4(p, 1.0);
    Projected out;
    out.w = clip.w;
    if (!(clip.w > 0.0)) return out;
    out.x = (clip.x / clip.w + 1.0) * 0.5 * double(camera.size.width);
    out.y = (clip.y / clip.w + 1.0) * 0.5 * double(camera.size.height);
    out.depth = clip.z / clip.w;
    return out;
}

}  // namespace vqm::render
