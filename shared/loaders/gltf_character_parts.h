#pragma once
// The parts of the glTF character loader (loaders/gltf_character.h), shared by its source
// files: gltf_character.cpp (the file, the node graph, putting it together),
// gltf_character_accessors.cpp, gltf_character_skeleton.cpp, gltf_character_mesh.cpp and
// gltf_character_animation.cpp. Internal to the loader.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "crowd/character.h"
#include "loaders/tinygltf.h"

namespace tessera::gltf_character {

// ---- accessors (gltf_character_accessors.cpp) ----

// Component types, as a bit set.
enum ComponentBits : uint32_t {
    kByte = 1u << 0,
    kUnsignedByte = 1u << 1,
    kShort = 1u << 2,
    kUnsignedShort = 1u << 3,
    kUnsignedInt = 1u << 4,
    kFloat = 1u << 5,
};

// Whether integer components must be normalized, must not be, or may be either.
enum class Normalized : uint8_t { Required, Forbidden, Either };

// What a use of an accessor allows.
struct AccessorRule {
    int type;                  // TINYGLTF_TYPE_*
    uint32_t component_types;  // ComponentBits
    Normalized normalized;
};

// The elements of an accessor, each of `components` numbers: floats as they are, normalized
// integers mapped to [0, 1] or [-1, 1] as the spec says, other integers as their values.
struct AccessorValues {
    size_t count = 0;
    size_t components = 0;
    uint32_t component_bits = 0;  // the accessor's component type, as a ComponentBits bit
    std::vector<double> values;   // count * components, element after element

    double at(size_t element, size_t component) const { return values[element * components + component]; }
};

// The parsed file and what every part needs of it.
struct Context {
    const tinygltf::Model& model;
    std::string source;        // the file, as errors name it
    std::vector<int> parents;  // by node: its parent node, -1 for none; the graph is a forest
    // What the file may make the loader decode and build, in bytes (charge), bounded by its
    // data: accessors shared by many primitives or channels could otherwise expand it without
    // limit.
    uint64_t budget = 0;
    uint64_t charged = 0;
    std::vector<std::optional<AccessorValues>> decoded;  // by accessor: read once (readAccessor)

    // Throws InputError("SOURCE: problem") (on one line).
    [[noreturn]] void fail(std::string_view problem) const;

    // Counts `bytes` against the budget; fails naming `what` past it.
    void charge(uint64_t bytes, std::string_view what);
};

// Reads accessor `index` (sparse or not, with or without a bufferView) for the use `what`,
// checked against `rule` and against the buffers' real sizes. Each accessor is decoded once.
const AccessorValues& readAccessor(Context& context, int index, const AccessorRule& rule, const std::string& what);

// The index of element `index` of a list of `size`, or fails naming `what`.
size_t checkedIndex(const Context& context, int index, size_t size, const std::string& what);

// ---- skeleton (gltf_character_skeleton.cpp) ----

struct Skeleton {
    std::vector<Joint> joints;            // parents before children
    std::vector<int> joint_of_node;       // by node: its joint, or -1
    std::vector<uint16_t> joint_of_slot;  // by position in the skin's joints array: its joint
};

// The skeleton of skin `skin`, which exists.
Skeleton readSkeleton(Context& context, int skin);

// The local transform of node `node` (its matrix, or T * R * S), checked to be finite.
glm::dmat4 localTransform(const Context& context, int node);

// ---- mesh (gltf_character_mesh.cpp) ----

// Appends the triangles of mesh `mesh` (which exists) to `character`: its vertices, indices,
// skin and charts, and sets its colour.
void readMesh(Context& context, int mesh, const Skeleton& skeleton, Character& character);

// ---- animations (gltf_character_animation.cpp) ----

// Every animation of the file (at least the "rest" one).
std::vector<Animation> readAnimations(Context& context, const Skeleton& skeleton);

}  // namespace tessera::gltf_character
