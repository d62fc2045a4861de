// The readers and writers of each format behind openPointReader and openPointWriter
// (point_file.cpp): one source file per format (ply.cpp, xyz.cpp, raw.cpp, las.cpp, pcd.cpp),
// each exposing only these functions.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vqm/io/point_file.hpp"

namespace vqm::io::detail {

// A reader whose open() has read its header, as the PointReader openPointReader returns; the
// error of open() otherwise.
template <typename R>
Result<std::unique_ptr<PointReader>> openedReader(std::unique_ptr<R> r) {
    if (auto s = r->open(); !s) return s.error();
    return std::unique_ptr<PointReader>(std::move(r));
}

// Which PLY vertex property each slot is: -1 an extra, 0..2 x y z, 3..5 nx ny nz (the PLY reader
// and writer, and the XYZ writer of a PLY's points).
std::vector<int> vertexRoles(const PointLayout& l);

Result<std::unique_ptr<PointReader>> openPlyReader(int fd, std::string name);
std::unique_ptr<PointWriter> makePlyWriter(int fd, std::string name, const PointLayout& layout,
                                           const PointLayout& source);

std::unique_ptr<PointReader> makeXyzReader(int fd, std::string name);
std::unique_ptr<PointWriter> makeXyzWriter(int fd, std::string name, const PointLayout& source);

// `format` is FileFormat::f32 or FileFormat::f64.
Result<std::unique_ptr<PointReader>> openRawReader(int fd, std::string name, FileFormat format);
std::unique_ptr<PointWriter> makeRawWriter(int fd, std::string name, FileFormat format);

Result<std::unique_ptr<PointReader>> openLasReader(int fd, std::string name);
std::unique_ptr<PointWriter> makeLasWriter(int fd, std::string name, const PointLayout& layout);
Result<PointLayout> lasOutputLayout(const PointLayout& in);

Result<std::unique_ptr<PointReader>> openPcdReader(int fd, std::string name);
std::unique_ptr<PointWriter> makePcdWriter(int fd, std::string name, const PointLayout& layout);
Result<PointLayout> pcdOutputLayout(const PointLayout& in, FileSpec out);

}  // namespace vqm::io::detail
