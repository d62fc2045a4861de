// PCD, the Point Cloud Library's point file (v0.7, and the older v.5 without VERSION and
// VIEWPOINT lines), DATA ascii, binary and binary_compressed (LZF by liblzf, each field's values
// for all points stored one after another), read and written by vqm_io.
//
// A reader gives x y z (TYPE F, COUNT 1, one size) as PointBatch::xyz, normal_x normal_y
// normal_z (TYPE F, COUNT 1) as normals, and every other field, whatever its TYPE, SIZE and
// COUNT, as its extras: the fields' values in file order, little endian. A writer keeps every
// header line (comments, VERSION, FIELDS ... VIEWPOINT, POINTS, so an organised cloud keeps
// WIDTH x HEIGHT) as it was and writes its own DATA line. ascii and binary stream; a
// binary_compressed cloud is one LZF block whose layout is by field, so its reader and writer
// hold the whole uncompressed cloud in memory (its size is in the file's header).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vqm/io/point_file.hpp"

namespace vqm::io {

struct PcdField {
    std::string name;
    char type = 'F';  // I, U or F
    unsigned size = 4;
    std::uint32_t count = 1;
    std::size_t bytes() const { return std::size_t(size) * count; }
};

struct PcdInfo {
    // Every header line before DATA, verbatim (without its line end).
    std::vector<std::string> headerLines;
    std::vector<PcdField> fields;
    std::size_t recordSize = 0;  // bytes of one point: the sum of the fields' bytes
    std::uint64_t width = 0, height = 1;
    int xyz[3] = {-1, -1, -1};     // field indices
    int normal[3] = {-1, -1, -1};  // -1: no normals
};

}  // namespace vqm::io
