// The texts of vqm --help, vqm apply --help and vqm --version.
#include <string>

#include "commands.hpp"

#ifndef VQM_VERSION
#error "VQM_VERSION must be defined by the build (host/cli/CMakeLists.txt)"
#endif

namespace vqm::cli {
namespace {

constexpr std::string_view kApplyUsage =
    "Usage: vqm apply [TRANSFORM] [--device D] [--precision float|double] [--verify] [--summary]\n"
    "                 < in.xyz > out.xyz\n";

constexpr std::string_view kApplyBody = R"(
Reads points on standard input, one "x y z" line each, and writes each transformed point as one
"x y z" line on standard output, in input order, streaming (the input is never held whole).

Input: three numbers per line separated by spaces or tabs (CRLF line ends are accepted). Empty
lines, blank lines and lines whose first non-blank character is '#' are skipped and produce no
output. Any other line must hold exactly three numbers; "inf" and "nan" pass through. A bad line
stops vqm with one error naming its line number (counting every line from 1) and exit status 1;
the points before it have been written, so such output is incomplete.
Output: each number in the shortest form that reads back as the same value: at most 9
significant digits in float precision, 17 in double.

Options:
  --precision float|double  arithmetic and output precision (default double); the chain is
                            composed in double, then rounded once to float
  --summary                 one line on standard error: points, precision, the device (and,
                            under auto, what it chose and why), seconds, million points per
                            second of the transform itself and overall (from the first read
                            to the last write; opening the device is not counted), and with
                            --verify the largest difference
  --verify                  also transform every point in double with the CPU reference and
                            compare: the summary gives the largest absolute and relative
                            difference, and vqm exits 1 if any coordinate differs by more than
                            16 eps (|v|_inf + ||M||_F |r|_2), eps = 2^-23 in float precision and
                            2^-52 in double (r the input point, [v, q, M] the chain); on a
                            Vulkan device in double precision 16 * 2^-23 ||M||_F |r - o|_2 is
                            added (o the batch's local origin, see below)
  -h, --help                this help

Double precision on a Vulkan device: the GPU computes in float, so each batch (65536 points) is
moved to a local origin o, the centre of its bounding box, in double; the GPU transforms the
float offsets r - o by R M, and T(o) is added back in double. The error is float rounding of
|M| |r - o| rather than of |M| |r| + |v|: close to double accuracy for data far from the origin
and small in extent, float accuracy of the extent otherwise. Use --device cpu for full double.

)";

constexpr std::string_view kExample = R"(
Example: scale x by 2, turn 90 degrees about z, then move by (1,2,3); then undo it:
  printf '1 1 1\n' | vqm apply --scale 2,1,1 --rotate 0,0,1,90 --translate 1,2,3
  4.440892098500626e-16 4 4           (0 4 4 to the rounding of a 90 degree turn, on the CPU)
  vqm apply --scale 2,1,1 --rotate 0,0,1,90 --translate 1,2,3 --invert < out.xyz
A chain: turn about z, then about x (the second transform applies to the result of the first):
  vqm apply --rotate 0,0,1,30 --then --rotate 1,0,0,90 --precision float < in.xyz

Exit status: 0 success; 1 bad data or another failure (a bad input line, a read or write
error, --invert of a chain with a singular scale); 2 bad usage (an unknown option, a bad option
value such as a zero --quat).
)";

constexpr std::string_view kVqmHead =
    R"(vqm: VQM transforms T = [v, q, M] (a translation, a unit quaternion and a 3x3 scale/shear
matrix), applied as T(r) = q (M r) q^-1 + v.

Usage: vqm apply [TRANSFORM] [--device D] [--precision float|double] [--verify] [--summary]
                 < in.xyz > out.xyz
       vqm transform IN OUT [TRANSFORM] [--device D] [--verify] [--quiet] ...
       vqm devices [--device D]
       vqm bench [--device D|all] [--size N] [--json FILE] [--repetitions K]
       vqm pose MODEL [--animation NAME|INDEX] [--time S] [--loop] [--skin INDEX] [--device D]
       vqm skin MODEL OUT.ply|OUT.obj [--animation NAME|INDEX] [--time S] [--device D]
       vqm skin MODEL --instances K [--time-step DT] [--device D]
       vqm --help | --version
       vqm help apply | transform | devices | bench | pose | skin

Commands:
  apply      transform "x y z" points from standard input to standard output on the native
             CPU path or a Vulkan device; vqm apply --help says more
  transform  transform a point file (PLY, XYZ text, .f32, .f64) into a new file, streamed,
             keeping every other attribute; vqm transform --help says more
  devices    list the Vulkan devices and say which one --device auto chooses, and why
  bench      measure VQM throughput on each device beside its copy bandwidth (the
             roofline); vqm bench --help says more
  pose       pose a glTF model at an animation time and print its skin's joints as JSON
  skin       skin a glTF model's meshes at an animation time into a PLY or OBJ file, or many
             instances on the device with a throughput report

)";

}  // namespace

std::string_view applyHelp() {
    static const std::string text = std::string(kApplyUsage) + std::string(kApplyBody) +
                                    std::string(deviceOptionHelp()) + "\n" +
                                    std::string(transformOptionsHelp()) + std::string(kExample);
    return text;
}

std::string_view vqmHelp() {
    static const std::string text = std::string(kVqmHead) + std::string(deviceOptionHelp()) + "\n" +
                                    std::string(transformOptionsHelp()) + std::string(kExample);
    return text;
}

std::string_view vqmVersion() {
    return VQM_VERSION;
}

}  // namespace vqm::cli
