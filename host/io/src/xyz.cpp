// XYZ text reader and writer (point_file.hpp): x y z and any further columns per line.
#include "byte_stream.hpp"
#include "formats.hpp"

namespace vqm::io {

using namespace detail;

namespace {

class XyzReader final : public FileReader {
  public:
    XyzReader(int fd, std::string name) : FileReader(fd, std::move(name)) {
        layout_.format = FileFormat::xyz;
        layout_.coordType = ScalarType::float64;
    }
    Status read(PointBatch& b, std::size_t maxPoints) override {
        b.clear();
        std::string_view line;
        while (b.size() < maxPoints) {
            if (b.extra.size() >= kMaxBatchExtraBytes) return {};
            auto more = in_.line(line);
            if (!more) return more.error();
            if (!*more) {
                b.end = true;
                break;
            }
            ++lineNo_;
            std::size_t i = 0;
            auto blank = [&](char c) { return c == ' ' || c == '\t'; };
            while (i < line.size() && blank(line[i])) ++i;
            if (i == line.size() || line[i] == '#') continue;
            double v[3];
            for (int k = 0; k < 3; ++k) {
                while (i < line.size() && blank(line[i])) ++i;
                std::size_t j = i;
                while (j < line.size() && !blank(line[j])) ++j;
                if (j == i)
                    return makeError(Errc::parse, in_.name() + ": line " + std::to_string(lineNo_) +
                                                      ": fewer than 3 numbers");
                if (!parseDouble(line.substr(i, j - i), v[k]))
                    return makeError(Errc::parse, in_.name() + ": line " + std::to_string(lineNo_) +
                                                      ": '" + clip(line.substr(i, j - i)) +
                                                      "' is not a number");
                i = j;
            }
            b.xyz.insert(b.xyz.end(), v, v + 3);
            const std::string_view rest = line.substr(i);
            b.extra.insert(b.extra.end(), rest.begin(), rest.end());
            b.extraEnd.push_back(b.extra.size());
        }
        return {};
    }
    Status finish() override { return {}; }

  private:
    std::uint64_t lineNo_ = 0;
};

class XyzWriter final : public PointWriter {
  public:
    XyzWriter(int fd, std::string name, PointLayout source)
        : out_(fd, std::move(name)), source_(std::move(source)) {
        if (source_.format == FileFormat::ply) roles_ = vertexRoles(source_);
    }
    Status begin() override { return {}; }
    Status write(const PointBatch& b, bool textFloat) override {
        std::string text;
        auto num = [&](double v) {
            if (textFloat)
                formatFloat(static_cast<float>(v), text);
            else
                formatDouble(v, text);
        };
        const PlyElement* v =
            source_.format == FileFormat::ply ? &source_.elements[source_.vertexElement] : nullptr;
        for (std::size_t i = 0; i < b.size(); ++i) {
            for (int k = 0; k < 3; ++k) {
                if (k) text += ' ';
                num(b.xyz[3 * i + k]);
            }
            const std::size_t from = b.extraEnd.empty() || i == 0 ? 0 : b.extraEnd[i - 1];
            if (v == nullptr) {
                if (!b.extraEnd.empty())
                    text.append(reinterpret_cast<const char*>(b.extra.data()) + from,
                                b.extraEnd[i] - from);
            } else {
                const unsigned char* ex = b.extra.data() + from;
                for (std::size_t p = 0; p < v->properties.size(); ++p) {
                    const PlyProperty& prop = v->properties[p];
                    const int role = roles_[p];
                    if (role >= 0 && role < 3) continue;
                    text += ' ';
                    if (role >= 3) {
                        num(b.normals[3 * i + role - 3]);
                        continue;
                    }
                    std::size_t items = 1;
                    if (prop.list) {
                        items = static_cast<std::size_t>(loadScalar(ex, prop.countType));
                        formatScalar(ex, prop.countType, text);
                        ex += scalarSize(prop.countType);
                    }
                    for (std::size_t k = 0; k < items; ++k) {
                        if (prop.list) text += ' ';
                        formatScalar(ex, prop.type, text);
                        ex += scalarSize(prop.type);
                    }
                }
            }
            text += '\n';
            if (text.size() > 65536) {
                if (auto s = out_.put(text); !s) return s;
                text.clear();
            }
        }
        return out_.put(text);
    }
    Status finish(std::uint64_t) override { return out_.flush(); }

  private:
    ByteWriter out_;
    PointLayout source_;
    std::vector<int> roles_;
};

}  // namespace

namespace detail {

std::unique_ptr<PointReader> makeXyzReader(int fd, std::string name) {
    return std::make_unique<XyzReader>(fd, std::move(name));
}

std::unique_ptr<PointWriter> makeXyzWriter(int fd, std::string name, const PointLayout& source) {
    return std::make_unique<XyzWriter>(fd, std::move(name), source);
}

}  // namespace detail

}  // namespace vqm::io
