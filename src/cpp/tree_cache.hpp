// On-disk cache of the meshes' sphere trees (sphere_tree.hpp) and the joint tables
// (joint_table.hpp), so that a new process does not build them again (a tree ~0.1 s per 1000
// triangles, the dual arm's meshes most of a second; a joint table 1-3 s).
// Plain C++ (no Coal, Pinocchio or Eigen).
//
// One file per tree, named by the mesh content's 64-bit hash and the build's leaf radius. A
// file is used only when everything checks: its format version, its size, a checksum over its
// whole content, the mesh it was built from (vertices and triangles, compared in full with the
// mesh at hand) and the tree's structure (child ranges, triangle indices, finite radii). Anything
// else (absent, truncated, corrupt, another mesh) is ignored and the tree is built and written
// again. Writes go to a temporary file first, then are renamed, so readers never see half a
// file; a folder that cannot be written only costs the build next time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "joint_table.hpp"
#include "sphere_tree.hpp"

namespace hp::layer {

/// The cache folder; "" (the default) turns the cache off. Created on first write.
void set_tree_cache_dir(const std::string& dir);
std::string tree_cache_dir();

/// The tree of the mesh (V, T) built to `leaf_radius`, saved under `hash`; null when there is
/// no valid file for it.
std::shared_ptr<const SphereTree> load_tree(std::uint64_t hash, const std::vector<double>& V,
                                            const std::vector<int>& T, double leaf_radius);

/// Save tree t of a mesh (its V and T), built to `leaf_radius`, under `hash` (errors ignored).
void save_tree(std::uint64_t hash, const SphereTree& t, double leaf_radius);

/// The joint table (joint_table.hpp) saved under `key` (the bytes of everything it depends on,
/// compared in full), from the same folder; null when there is no valid file for it.
std::shared_ptr<const JointTable> load_table(const std::string& key);

/// Save table t under `key` (errors ignored).
void save_table(const std::string& key, const JointTable& t);

}  // namespace hp::layer
