// Helpers the property tests of vqm.hpp and paper.hpp share: the worst case of a seeded run,
// random transforms in T, and rotations about the axes. Tests only; never installed.
#pragma once

#include <cmath>
#include <limits>

#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {

inline constexpr double kPi = 3.14159265358979323846;

// The worst case of a property test, so a failure names the case instead of flooding the log.
// A NaN error counts as infinite.
struct Worst {
    double err = 0.0;
    int index = -1;
    void add(double e, int i) {
        if (std::isnan(e)) e = std::numeric_limits<double>::infinity();
        if (e > err || index < 0) {
            err = e;
            index = i;
        }
    }
};

template <typename T>
BasicVQM<T> randomVQM(Random& rng, bool generalM) {
    return rng.vqm(generalM).cast<T>();
}

template <typename T>
Quat<T> rotZ(double degrees) {
    return quatAxisAngle(Vec3<T>(T(0), T(0), T(1)), T(degrees * kPi / 180.0)).value();
}
template <typename T>
Quat<T> rotX(double degrees) {
    return quatAxisAngle(Vec3<T>(T(1), T(0), T(0)), T(degrees * kPi / 180.0)).value();
}

}  // namespace vqm::test
