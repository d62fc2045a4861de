// LAS 1.0 to 1.4 (ASPRS), point data record formats 0 to 10, read and written by vqm_io.
//
// A reader gives each point's X Y Z (int32 x scale + offset, decoded in double) as
// PointBatch::xyz and the rest of its record, verbatim, as its extras; a writer encodes the
// coordinates back with the input's scale and LasInfo's (possibly new) offset and writes every
// other byte of every record as it came. The header is kept byte for byte except the offsets
// (when changed), the bounding box and the point counts, which the writer sets from the points it
// wrote; every VLR (and any bytes before the points) and everything after the points (EVLRs,
// waveform data) are kept, so the 1.3 waveform and 1.4 EVLR start offsets stay right.
// LAZ (compressed LAS) is refused with an error that names it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vqm/io/point_file.hpp"

namespace vqm::io {

struct LasInfo {
    std::vector<unsigned char> header;  // the public header block as read (its declared size)
    std::vector<unsigned char> vlrs;    // every byte from the header's end to the points
    unsigned versionMinor = 2;
    unsigned pointFormat = 0;
    std::uint32_t recordLength = 0;
    std::uint64_t pointOffset = 0;  // offset to point data
    std::uint64_t count = 0;        // point records (the 1.4 64-bit count where it is set)
    double scale[3] = {1, 1, 1};
    double offset[3] = {0, 0, 0};      // the input's, or in an output layout the one to write
    bool offsetChanged = false;        // set by fitLasOffset
    bool coordinateSystem = false;     // a LASF_Projection VLR or EVLR (GeoTIFF keys, WKT)
    std::string coordinateSystemWhat;  // e.g. "GeoTIFF (34735)", "WKT (2112)"
    std::array<double, 6> bounds{};    // the header's min x y z, max x y z
};

// Minimum record length of point data record format 0..10 (20, 28, 26, 34, 57, 63, 30, 36, 38,
// 59, 67).
std::uint32_t lasMinimumRecordLength(unsigned format) noexcept;

// For an output layout of LAS: `lo`/`hi` bound the transformed points (the input's header box,
// transformed). When a coordinate of that box would not fit int32 with the current offset, a
// new offset (the box's centre, rounded to a multiple of 1000 x scale where that fits) is
// chosen and offsetChanged set. Errc::unsupported when the box is not finite or wider than int32
// x scale; the offsets of the coordinates before the failing one may then have changed.
Status fitLasOffset(PointLayout& out, const std::array<double, 3>& lo,
                    const std::array<double, 3>& hi);

}  // namespace vqm::io
