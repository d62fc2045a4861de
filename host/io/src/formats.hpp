// The LAS and PCD readers and writers behind openPointReader/openPointWriter (point_file.cpp).
#pragma once

#include <memory>
#include <string>

#include "vqm/io/point_file.hpp"

namespace vqm::io::detail {

Result<std::unique_ptr<PointReader>> openLasReader(int fd, std::string name);
std::unique_ptr<PointWriter> makeLasWriter(int fd, std::string name, const PointLayout& layout);
Result<PointLayout> lasOutputLayout(const PointLayout& in);

Result<std::unique_ptr<PointReader>> openPcdReader(int fd, std::string name);
std::unique_ptr<PointWriter> makePcdWriter(int fd, std::string name, const PointLayout& layout);
Result<PointLayout> pcdOutputLayout(const PointLayout& in, FileSpec out);

}  // namespace vqm::io::detail
