// The LAS and PCD readers and writers behind openPointReader/openPointWriter (point_file.cpp).
#pragma once

#include <memory>
#include <string>

#include "vqm/io/point_file.hpp"

namespace vqm::io::detail {

// A reader whose open() has read its header, as the PointReader openPointReader returns.
template <typename R>
Result<std::unique_ptr<PointReader>> openedReader(std::unique_ptr<R> r) {
    if (auto s = r->open(); !s) return s.error();
    return std::unique_ptr<PointReader>(std::move(r));
}

Result<std::unique_ptr<PointReader>> openLasReader(int fd, std::string name);
std::unique_ptr<PointWriter> makeLasWriter(int fd, std::string name, const PointLayout& layout);
Result<PointLayout> lasOutputLayout(const PointLayout& in);

Result<std::unique_ptr<PointReader>> openPcdReader(int fd, std::string name);
std::unique_ptr<PointWriter> makePcdWriter(int fd, std::string name, const PointLayout& layout);
Result<PointLayout> pcdOutputLayout(const PointLayout& in, FileSpec out);

}  // namespace vqm::io::detail
