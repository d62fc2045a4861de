// Uses the installed (or add_subdirectory'd) vqm: MATH.md test vector 3, parent o child.
#include <cmath>
#include <cstdio>

#include <vqm/vqm.hpp>

int main() {
    using namespace vqm;
    const auto rx90 = quatAxisAngle(Vec3<double>(1, 0, 0), std::acos(-1.0) / 2).value();
    const auto rz90 = quatAxisAngle(Vec3<double>(0, 0, 1), std::acos(-1.0) / 2).value();
    const VQMd parent(Vec3<double>(0, 0, 5), rx90, diagonal(Vec3<double>(1, 2, 3)));
    const VQMd child(Vec3<double>(1, 0, 0), rz90, diagonal(Vec3<double>(2, 1, 1)));
    const Vec3<double> p = (parent * child) * Vec3<double>(1, 1, 1);
    const bool ok = std::abs(p.x) < 1e-12 && std::abs(p.y + 3) < 1e-12 && std::abs(p.z - 9) < 1e-12;
    std::printf("consumer: (P o C)(1,1,1) = (%g, %g, %g) %s\n", p.x, p.y, p.z, ok ? "ok" : "WRONG");
    return ok ? 0 : 1;
}
