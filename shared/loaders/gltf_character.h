#pragma once
// Loading a skinned, animated character (crowd/character.h) from a glTF 2.0 file: .gltf with
// external or data: buffers, or .glb.
//
// What is read
//   The character is the skinned mesh of the first node, in node order, that has both a
//   "mesh" and a "skin" (whether or not a scene reaches it). The node's own transform is
//   ignored, as glTF says of skinned meshes. Every other node's mesh is ignored (one warning).
//   All of the mesh's TRIANGLES primitives, indexed or not, are merged into the one Character
//   mesh; TRIANGLE_STRIP and TRIANGLE_FAN are turned into triangles, POINTS and LINES
//   primitives are skipped (one warning). Textures and images are never loaded.
//
// Vertices and charts (the dissertation's UV-guided rebuild)
//   glTF already stores one vertex per attribute tuple. The loader keeps one vertex for every
//   distinct (POSITION, NORMAL, TEXCOORD_0, joints, weights) tuple of a primitive, merging
//   exact (bitwise) duplicates only: vertices that differ in any attribute, a texture seam's
//   two sides for instance, are never welded. Vertices no triangle uses are dropped, and
//   vertices of different primitives are never merged. chart[v] is the connected component
//   (by shared vertex indices, after the merge) of the triangles v belongs to; components are
//   numbered 0, 1, ... in the order of their first triangle, over the primitives in order, so
//   a primitive boundary is also a chart boundary. A primitive without NORMAL gets smooth
//   area-weighted normals computed over its triangles, across vertices of equal position
//   (computeNormals, scene/scene.h); one with zero-length normals too (with a warning).
//   TEXCOORD_0 may be missing (it then plays no part in the merge).
//   POSITION, NORMAL and TEXCOORD_0 may be float or, as KHR_mesh_quantization allows, integer
//   (normalized or not) accessors.
//
// Skin weights
//   Every primitive needs JOINTS_0 and WEIGHTS_0; further sets (JOINTS_1 / WEIGHTS_1, ...)
//   are read when present. Joints are unsigned byte or unsigned short VEC4, weights float or
//   normalized unsigned byte / short VEC4. All of a vertex's influences are gathered
//   (weights of the same joint added), the 4 largest kept, sorted by decreasing weight
//   (ties: the lower Character joint first, so the file's joint order does not matter), and
//   renormalised to sum to one; unused slots are joint 0, weight 0. A vertex whose weights
//   over all its sets do not sum to one within 2e-3 plus half a quantization step per
//   weight of the integer types (2 / 255 per unsigned byte set) is normalised too, and
//   counted: one warning per file gives the count.
//   Vertices' joints are indices into Character::joints (after the reordering below).
//
// Skeleton
//   The joints are the skin's joints, reordered parents before children (the skin's order
//   where it is already so); Joint::parent is the nearest ancestor node that is a joint of the
//   skin, -1 for none. A root's root_parent is the global transform of its parent node (the
//   product of the local transforms of the nodes above it), identity when it has none. rest is
//   the node's translation / rotation / scale, or its matrix decomposed into them (a matrix
//   that is not one, a sheared one for instance, is an error). inverse_bind comes from
//   inverseBindMatrices (MAT4 float, at least one per joint), identity when absent. name is
//   the node's name, "node N" when it has none. skin.skeleton is not used.
//
// Animations
//   Every animation of the file becomes an Animation, in file order, named as in the file or
//   "animation N" (N its index). Its channels that target a joint's translation, rotation or
//   scale become AnimationChannels with the sampler's keys: interpolation LINEAR, STEP or
//   CUBICSPLINE (three values per key: in-tangent, value, out-tangent); times a float SCALAR
//   accessor, finite, >= 0 and strictly increasing; translation and scale values float VEC3,
//   rotations float or normalized integer VEC4 (decoded as the spec says; the values, not the
//   tangents, normalised to unit length). Channels of morph target weights, of nodes that are
//   not joints of the skin, of unknown paths or without a node are ignored (one warning per
//   kind). duration is the last key time of its channels (0 without channels). A file
//   without animations gets one, "rest", with no channels and duration 0.
//   walk_speed is 0 (glTF carries no such thing).
//
// The rest
//   color is the base colour factor of the material of the first primitive read (grey
//   without one); name is the file's stem.
//
// Errors
//   The file is untrusted: anything malformed throws InputError("FILE: problem") on one line,
//   never crashes or hangs. Among the problems: no node with both a mesh and a skin, a joint
//   index past the skin's joints ("joint out of range"), a NaN, infinite or negative weight, a
//   vertex whose weights are all zero, a skin joint that is not a node or is listed twice, a
//   joint whose parent chain leaves the skin's joints and comes back in ("joint outside the
//   skeleton"), more than kMaxJoints joints, an animated node that has a matrix, a target
//   animated twice by one animation, key times not finite, negative or not increasing, values
//   not finite, accessors of the wrong type, component type or count, or past the end of
//   their data (a truncated buffer), node graphs with cycles, nodes of two parents or chains
//   deeper than 1000 levels, compressed meshes (Draco, meshopt), files over 512 MiB, and what
//   tinygltf itself rejects. The result passes validateCharacter().

#include <filesystem>

#include "crowd/character.h"

namespace tessera {

// Loads the character of the glTF 2.0 file `path` as described above.
Character loadGltfCharacter(const std::filesystem::path& path);

}  // namespace tessera
