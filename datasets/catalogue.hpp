// Mesh catalogue: the real meshes that Debian's libcgal-demo ships in
// /usr/share/doc/libcgal-dev/data.tar.gz (override with $PCB_CGAL_DATA). A mesh is extracted once
// into the cache folder ($PCB_CACHE_DIR, else $XDG_CACHE_HOME/pcbench, else ~/.cache/pcbench)
// and kept in memory after its first load.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// Names the catalogue offers (file stems under data/meshes/ of the archive).
const std::vector<std::string>& catalogue_names();

/// Path of the CGAL data archive in use.
std::string cgal_data_archive();

/// Path of the extracted mesh file, extracting it when needed. Throws pcb::Error naming the
/// Debian package when the archive is absent.
std::string catalogue_mesh_path(const std::string& name);

/// The mesh, loaded once per process (thread-safe).
std::shared_ptr<const Mesh> catalogue_mesh(const std::string& name);

}  // namespace pcb
