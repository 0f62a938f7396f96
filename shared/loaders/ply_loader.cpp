#include "loaders/ply_loader.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <spdlog/spdlog.h>

#include "util/error.h"
#include "util/file.h"

namespace tessera {
namespace {

constexpr uint32_t kDefaultColor = packColor(0.8f, 0.8f, 0.8f);

enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };

enum class ScalarType { Int8, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

struct PlyProperty {
    std::string name;
    ScalarType type = ScalarType::Float32;  // of the values (list items for a list)
    bool is_list = false;
    ScalarType count_type = ScalarType::Uint8;
};

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

struct PlyHeader {
    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    size_t data_offset = 0;  // first byte after end_header's line
};

// The PLY type names, both the classic and the sized spellings.
std::optional<ScalarType> scalarType(std::string_view name)
{
    static constexpr std::pair<std::string_view, ScalarType> kNames[] = {
        {"char", ScalarType::Int8},     {"int8", ScalarType::Int8},       {"uchar", ScalarType::Uint8},
        {"uint8", ScalarType::Uint8},   {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
        {"ushort", ScalarType::Uint16}, {"uint16", ScalarType::Uint16},   {"int", ScalarType::Int32},
        {"int32", ScalarType::Int32},   {"uint", ScalarType::Uint32},     {"uint32", ScalarType::Uint32},
        {"float", ScalarType::Float32}, {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
        {"float64", ScalarType::Float64},
    };
    for (const auto& [text, type] : kNames) {
        if (text == name) return type;
    }
    return std::nullopt;
}

size_t scalarSize(ScalarType type)
{
    switch (type) {
    case ScalarType::Int8:
    case ScalarType::Uint8: return 1;
    case ScalarType::Int16:
    case ScalarType::Uint16: return 2;
    case ScalarType::Int32:
    case ScalarType::Uint32:
    case ScalarType::Float32: return 4;
    case ScalarType::Float64: return 8;
    }
    return 0;
}

// Doubles beyond float range become infinities (a plain cast would be undefined).
float toFloat(double value)
{
    if (std::fabs(value) > std::numeric_limits<float>::max()) return value < 0 ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
    return static_cast<float>(value);
}

template <typename Bits>
Bits byteSwap(Bits bits)
{
    Bits out = 0;
    for (size_t i = 0; i < sizeof(Bits); ++i) {
        out = static_cast<Bits>((out << 8) | (bits & 0xFF));
        bits = static_cast<Bits>(bits >> 8);
    }
    return out;
}

bool isInteger(ScalarType type)
{
    return type != ScalarType::Float32 && type != ScalarType::Float64;
}

[[noreturn]] void fail(const std::string& source, std::string_view problem)
{
    std::string message = source + ": " + std::string(problem);
    // One line for the user, whatever the file name or header held.
    std::replace_if(message.begin(), message.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }, ' ');
    throw InputError(message);
}

// Reads a regular file whole (util/file.h: never FIFOs or devices).
std::vector<char> readFile(const std::filesystem::path& path, const std::string& source)
{
    std::ifstream in;
    uint64_t size = 0;
    std::string error;
    if (!openRegularFile(path, in, size, error)) fail(source, "cannot read file: " + error);
    std::vector<char> bytes(static_cast<size_t>(size));
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (static_cast<uint64_t>(in.gcount()) != size) fail(source, "cannot read file: read error");
    return bytes;
}

std::vector<std::string_view> splitWords(std::string_view line)
{
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        size_t start = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

// ---- header ----------------------------------------------------------------------------------

class HeaderParser {
public:
    HeaderParser(std::string_view data, const std::string& source) : data_(data), source_(source) {}

    PlyHeader parse()
    {
        std::optional<std::string_view> first = nextLine();
        if (!first || *first != "ply") fail(source_, "not a PLY file (it does not start with \"ply\")");
        bool have_format = false;
        while (std::optional<std::string_view> line = nextLine()) {
            std::vector<std::string_view> words = splitWords(*line);
            if (words.empty()) continue;
            std::string_view keyword = words[0];
            if (keyword == "end_header") {
                if (!have_format) fail(source_, "the header has no format line");
                header_.data_offset = pos_;
                return std::move(header_);
            }
            if (keyword == "format") {
                parseFormat(words);
                have_format = true;
            } else if (keyword == "element") {
                parseElement(words);
            } else if (keyword == "property") {
                parseProperty(words);
            } else if (keyword != "comment" && keyword != "obj_info") {
                // Some exporters (old Blender) write bare text lines; treat them as comments.
                spdlog::warn("{}: ignoring unknown PLY header line {}", source_, line_number_);
            }
        }
        fail(source_, "the header has no end_header line");
    }

private:
    std::string_view data_;
    const std::string& source_;
    size_t pos_ = 0;
    size_t line_number_ = 0;
    PlyHeader header_;

    // The next line without its "\n" or "\r\n" and trailing blanks; nullopt at the end.
    std::optional<std::string_view> nextLine()
    {
        if (pos_ >= data_.size()) return std::nullopt;
        size_t end = data_.find('\n', pos_);
        if (end == std::string_view::npos) end = data_.size();
        std::string_view line = data_.substr(pos_, end - pos_);
        pos_ = end < data_.size() ? end + 1 : end;
        ++line_number_;
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
        return line;
    }

    [[noreturn]] void failLine(std::string_view problem) const
    {
        fail(source_, fmt::format("header line {}: {}", line_number_, problem));
    }

    void parseFormat(const std::vector<std::string_view>& words)
    {
        if (words.size() < 2) failLine("format line without a format");
        if (words[1] == "ascii") header_.format = PlyFormat::Ascii;
        else if (words[1] == "binary_little_endian") header_.format = PlyFormat::BinaryLittleEndian;
        else if (words[1] == "binary_big_endian") header_.format = PlyFormat::BinaryBigEndian;
        else failLine(fmt::format("unknown format \"{}\"", words[1]));
    }

    void parseElement(const std::vector<std::string_view>& words)
    {
        if (words.size() != 3) failLine("expected \"element NAME COUNT\"");
        PlyElement element;
        element.name = std::string(words[1]);
        const char* end = words[2].data() + words[2].size();
        auto [ptr, ec] = std::from_chars(words[2].data(), end, element.count);
        if (ec != std::errc() || ptr != end) failLine(fmt::format("element count \"{}\" is not a valid count", words[2]));
        header_.elements.push_back(std::move(element));
    }

    ScalarType type(std::string_view name) const
    {
        std::optional<ScalarType> t = scalarType(name);
        if (!t) failLine(fmt::format("unknown property type \"{}\"", name));
        return *t;
    }

    void parseProperty(const std::vector<std::string_view>& words)
    {
        if (header_.elements.empty()) failLine("property before any element");
        PlyProperty property;
        if (words.size() >= 2 && words[1] == "list") {
            if (words.size() != 5) failLine("expected \"property list COUNT_TYPE ITEM_TYPE NAME\"");
            property.is_list = true;
            property.count_type = type(words[2]);
            if (!isInteger(property.count_type)) failLine("a list count type must be an integer type");
            property.type = type(words[3]);
            property.name = std::string(words[4]);
        } else {
            if (words.size() != 3) failLine("expected \"property TYPE NAME\"");
            property.type = type(words[1]);
            property.name = std::string(words[2]);
        }
        header_.elements.back().properties.push_back(std::move(property));
    }
};

// ---- data ------------------------------------------------------------------------------------

// Reads scalars from the data section, ascii or binary; every read is bounds-checked.
class DataReader {
public:
    DataReader(std::string_view data, PlyFormat format, const std::string& source)
        : data_(data), format_(format), source_(source)
    {
    }

    size_t remaining() const { return data_.size() - pos_; }
    bool ascii() const { return format_ == PlyFormat::Ascii; }

    double read(ScalarType type)
    {
        return ascii() ? readAscii(type) : readBinary(type);
    }

    // A list length; checked against what is left so that a corrupt count fails fast.
    uint64_t readCount(ScalarType count_type, ScalarType item_type)
    {
        double value = read(count_type);
        if (value < 0) fail(source_, fmt::format("negative list length {} in the data", value));
        // n ascii tokens take at least 2n - 1 bytes.
        double most = ascii() ? (static_cast<double>(remaining()) + 1) / 2 : static_cast<double>(remaining() / scalarSize(item_type));
        if (value > most) truncated();
        return static_cast<uint64_t>(value);
    }

    void skip(ScalarType type, uint64_t count)
    {
        if (ascii()) {
            for (uint64_t i = 0; i < count; ++i) nextToken();
            return;
        }
        uint64_t size = scalarSize(type);
        if (count > remaining() / size) truncated();
        pos_ += static_cast<size_t>(count * size);
    }

    [[noreturn]] void truncated() const { fail(source_, "the data ends early (truncated file?)"); }

private:
    std::string_view data_;
    PlyFormat format_;
    const std::string& source_;
    size_t pos_ = 0;

    std::string_view nextToken()
    {
        auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
        while (pos_ < data_.size() && blank(data_[pos_])) ++pos_;
        size_t start = pos_;
        while (pos_ < data_.size() && !blank(data_[pos_])) ++pos_;
        if (pos_ == start) truncated();
        return data_.substr(start, pos_ - start);
    }

    double readAscii(ScalarType type)
    {
        std::string_view token = nextToken();
        if (token.size() > 1 && token[0] == '+') token.remove_prefix(1);  // from_chars takes no '+'
        double value = 0;
        const char* end = token.data() + token.size();
        auto [ptr, ec] = std::from_chars(token.data(), end, value);
        if (ec != std::errc() || ptr != end) fail(source_, fmt::format("\"{}\" in the data is not a number", token.substr(0, 32)));
        if (isInteger(type) && value != std::floor(value))
            fail(source_, fmt::format("\"{}\" in the data is not an integer", token.substr(0, 32)));
        return value;
    }

    template <typename T>
    T take()
    {
        using Bits = std::conditional_t<sizeof(T) == 1, uint8_t,
                                        std::conditional_t<sizeof(T) == 2, uint16_t, std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>;
        if (remaining() < sizeof(T)) truncated();
        Bits bits;
        std::memcpy(&bits, data_.data() + pos_, sizeof(T));
        pos_ += sizeof(T);
        bool little = format_ == PlyFormat::BinaryLittleEndian;
        if constexpr (sizeof(T) > 1) {
            if (little != (std::endian::native == std::endian::little)) bits = byteSwap(bits);
        }
        return std::bit_cast<T>(bits);
    }

    double readBinary(ScalarType type)
    {
        switch (type) {
        case ScalarType::Int8: return take<int8_t>();
        case ScalarType::Uint8: return take<uint8_t>();
        case ScalarType::Int16: return take<int16_t>();
        case ScalarType::Uint16: return take<uint16_t>();
        case ScalarType::Int32: return take<int32_t>();
        case ScalarType::Uint32: return take<uint32_t>();
        case ScalarType::Float32: return take<float>();
        case ScalarType::Float64: return take<double>();
        }
        return 0;
    }
};

// Where the properties we draw sit in the vertex and face elements.
struct Layout {
    int position[3] = {-1, -1, -1};
    int normal[3] = {-1, -1, -1};
    int face_indices = -1;
    bool hasNormals() const { return normal[0] >= 0 && normal[1] >= 0 && normal[2] >= 0; }
};

class PlyReader {
public:
    PlyReader(const PlyHeader& header, std::string_view data, const std::string& source)
        : header_(header), reader_(data, header.format, source), source_(source)
    {
    }

    Scene read()
    {
        for (const PlyElement& element : header_.elements) checkCount(element);
        for (const PlyElement& element : header_.elements) {
            if (element.name == "vertex" && !have_vertices_) readVertices(element);
            else if (element.name == "face" && !have_faces_) readFaces(element);
            else skipElement(element);
        }
        if (!have_vertices_) fail(source_, "no vertex element");
        if (!have_faces_ || triangles_.empty()) fail(source_, "no faces (point clouds are not supported)");
        return buildScene();
    }

private:
    const PlyHeader& header_;
    DataReader reader_;
    const std::string& source_;
    std::vector<Vertex> vertices_;
    std::vector<uint32_t> triangles_;
    bool have_vertices_ = false;
    bool have_faces_ = false;
    bool have_normals_ = false;
    uint64_t skipped_faces_ = 0;

    // Rejects counts the file cannot hold before anything is allocated for them.
    void checkCount(const PlyElement& element) const
    {
        if (element.properties.empty() || element.count == 0) return;
        uint64_t min_item_bytes = 0;
        for (const PlyProperty& p : element.properties)
            min_item_bytes += reader_.ascii() ? 2 : scalarSize(p.is_list ? p.count_type : p.type);
        uint64_t room = reader_.ascii() ? reader_.remaining() + 1 : reader_.remaining();
        if (element.count > room / min_item_bytes)
            fail(source_, fmt::format("element {} declares {} items but the file has only {} bytes of data", element.name,
                                      element.count, reader_.remaining()));
    }

    void skipElement(const PlyElement& element)
    {
        if (element.properties.empty()) return;  // nothing stored, whatever the count
        for (uint64_t i = 0; i < element.count; ++i) {
            for (const PlyProperty& p : element.properties) skipProperty(p);
        }
    }

    void skipProperty(const PlyProperty& p)
    {
        if (p.is_list) reader_.skip(p.type, reader_.readCount(p.count_type, p.type));
        else reader_.skip(p.type, 1);
    }

    int scalarProperty(const PlyElement& element, std::string_view name) const
    {
        for (size_t i = 0; i < element.properties.size(); ++i) {
            if (element.properties[i].name != name) continue;
            if (element.properties[i].is_list) fail(source_, fmt::format("vertex property {} is a list", name));
            return static_cast<int>(i);
        }
        return -1;
    }

    void readVertices(const PlyElement& element)
    {
        Layout layout;
        const char* axes[3] = {"x", "y", "z"};
        const char* normal_axes[3] = {"nx", "ny", "nz"};
        for (int a = 0; a < 3; ++a) {
            layout.position[a] = scalarProperty(element, axes[a]);
            if (layout.position[a] < 0) fail(source_, fmt::format("the vertex element has no {} property", axes[a]));
            layout.normal[a] = scalarProperty(element, normal_axes[a]);
        }
        if (element.count > std::numeric_limits<uint32_t>::max()) fail(source_, fmt::format("too many vertices ({})", element.count));
        have_vertices_ = true;
        have_normals_ = layout.hasNormals();
        vertices_.resize(static_cast<size_t>(element.count));
        std::vector<double> values(element.properties.size());
        for (size_t v = 0; v < vertices_.size(); ++v) {
            for (size_t p = 0; p < element.properties.size(); ++p) {
                const PlyProperty& property = element.properties[p];
                if (property.is_list) skipProperty(property);
                else values[p] = reader_.read(property.type);
            }
            storeVertex(layout, values, v);
        }
    }

    void storeVertex(const Layout& layout, const std::vector<double>& values, size_t v)
    {
        Vertex& vertex = vertices_[v];
        for (int a = 0; a < 3; ++a) {
            vertex.position[a] = toFloat(values[layout.position[a]]);
            if (!std::isfinite(vertex.position[a])) fail(source_, fmt::format("vertex {} has a NaN or infinite position", v));
            if (have_normals_) vertex.normal[a] = toFloat(values[layout.normal[a]]);
        }
    }

    void readFaces(const PlyElement& element)
    {
        int list = -1;
        for (size_t i = 0; i < element.properties.size(); ++i) {
            const PlyProperty& p = element.properties[i];
            if (p.name == "vertex_indices" || p.name == "vertex_index") list = static_cast<int>(i);
        }
        if (list < 0 || !element.properties[list].is_list)
            fail(source_, "the face element has no vertex_indices list");
        if (!isInteger(element.properties[list].type)) fail(source_, "face vertex indices are not an integer type");
        have_faces_ = true;
        std::vector<uint32_t> polygon;
        for (uint64_t f = 0; f < element.count; ++f) {
            for (size_t p = 0; p < element.properties.size(); ++p) {
                if (static_cast<int>(p) == list) readPolygon(element.properties[p], f, polygon);
                else skipProperty(element.properties[p]);
            }
        }
        if (skipped_faces_ > 0) spdlog::warn("{}: skipped {} faces with fewer than 3 vertices", source_, skipped_faces_);
    }

    void readPolygon(const PlyProperty& property, uint64_t face, std::vector<uint32_t>& polygon)
    {
        uint64_t count = reader_.readCount(property.count_type, property.type);
        polygon.clear();
        for (uint64_t i = 0; i < count; ++i) {
            double index = reader_.read(property.type);
            // Checked against the vertex count once all elements are read (faces may come first).
            if (index < 0 || index > std::numeric_limits<uint32_t>::max())
                fail(source_, fmt::format("face {} has vertex index {}, out of range", face, index));
            polygon.push_back(static_cast<uint32_t>(index));
        }
        if (polygon.size() < 3) {
            ++skipped_faces_;
            return;
        }
        // Fan triangulation: exact for the convex polygons scanners write.
        for (size_t i = 1; i + 1 < polygon.size(); ++i) triangles_.insert(triangles_.end(), {polygon[0], polygon[i], polygon[i + 1]});
        if (triangles_.size() > std::numeric_limits<uint32_t>::max()) fail(source_, "too many triangles");
    }

    // Normalizes the file's normals; false if any is unusable.
    bool normalizeNormals()
    {
        for (Vertex& v : vertices_) {
            float length = glm::length(v.normal);
            if (!std::isfinite(length) || length < 1e-6f) return false;
            v.normal /= length;
        }
        return true;
    }

    Scene buildScene()
    {
        for (size_t i = 0; i < triangles_.size(); ++i) {
            if (triangles_[i] >= vertices_.size())
                fail(source_, fmt::format("face vertex index {} is out of range (the file has {} vertices)", triangles_[i],
                                          vertices_.size()));
        }
        if (!have_normals_ || !normalizeNormals()) {
            if (have_normals_) spdlog::warn("{}: zero or invalid normals; recomputing them", source_);
            computeNormals(vertices_, triangles_);
        }
        Scene scene;
        scene.name = source_;
        uint32_t mesh = scene.addMesh(vertices_, triangles_);
        scene.addObject(mesh, glm::mat4(1.0f), kDefaultColor);
        return scene;
    }
};

}  // namespace

Scene loadPly(const std::filesystem::path& path)
{
    std::string source = path.string();
    std::vector<char> bytes = readFile(path, source);
    std::string_view text(bytes.data(), bytes.size());
    PlyHeader header = HeaderParser(text, source).parse();
    Scene scene = PlyReader(header, text.substr(header.data_offset), source).read();
    validateScene(scene, source);
    return scene;
}

}  // namespace tessera
