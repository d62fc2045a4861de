// A LAS output under a transform: the output's offset fitted to the transformed points, and what
// a summary should tell the user about the offset and a coordinate system record.
#pragma once

#include <string>
#include <vector>

#include "vqm/io/las.hpp"
#include "vqm/io/point_file.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::io {

// For `out`, an output layout of LAS (out.las set) made from an input whose header is `in`:
// transforms the eight corners of the input's header box by `transform`, and fits out's offset
// so that the box's coordinates fit int32 at out's scale (fitLasOffset: the input's offset where
// it fits, else a new one, with out.las->offsetChanged set).
// Returns the notes for the summary, each one sentence without a final full stop: "LAS offset
// changed to X, Y, Z (...)" when the offset changed, and "the coordinate system record (WHAT)
// is kept as it was: ..." when out has a coordinate system record and the transform is not the
// identity. Fails as fitLasOffset does (the transformed box does not fit int32 at any offset).
Result<std::vector<std::string>> fitLasOutput(PointLayout& out, const LasInfo& in,
                                              const VQMd& transform);

}  // namespace vqm::io
