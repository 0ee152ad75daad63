// Catalogue of the real meshes and point sets that Debian's libcgal-demo ships in
// /usr/share/doc/libcgal-dev/data.tar.gz (override with $PCB_CGAL_DATA).
//
// Cache. On first use the archive's data/meshes/ and data/points_3/ folders are extracted, whole,
// into <cache>/cgal-data/ (<cache> = $PCB_CACHE_DIR, else $XDG_CACHE_HOME/pcbench, else
// ~/.cache/pcbench), and every file is read once with our readers to write the index
// <cache>/cgal-data/index.json: name, kind (mesh | points), file, vertex (point) count, face
// count (0 for point sets), whether a point set carries normals, and, for a file our readers
// cannot read, the reader's error instead of the counts. Extraction and index go to a private
// folder first, which is then renamed into place: concurrent processes never see half a
// catalogue (the loser of a race drops its copy). Later processes only read the index. The index
// records the archive's size; an archive of another size (another CGAL release) is an error that
// names the folder to delete. An index written by another catalogue version (kIndexVersion in
// catalogue.cpp: bump it when a reader or the naming changes what the index holds) or a deleted
// index.json is rebuilt from the extracted files.
//
// Names. A file's name is its stem ("bunny00" for meshes/bunny00.off); names are unique within a
// kind (a mesh and a point set may share one: "blobby" is meshes/blobby.off and
// points_3/blobby.xyz). When a stem occurs more than once in the same folder, the file whose
// extension comes first in the kind's order (meshes: .off .ply .obj .stl; point sets: .xyz .ply
// .pwn .off; any other extension after these) keeps the bare stem and the others keep their
// extension in the name: meshes "sphere" (sphere.off), "sphere.ply", "sphere.stl", "pig"
// (pig.off), "pig.stl"; point sets "kitten" (kitten.xyz), "kitten.off", "oni" (oni.ply),
// "oni.pwn", "cube" (cube.xyz), "cube.pwn".
//
// Readers. Meshes: core/io read_mesh (.off, .obj, .ply; polygons are fan-triangulated, so `faces`
// counts triangles). Point sets: read_cloud (.ply, .xyz); .pwn (CGAL's "x y z nx ny nz" text) is
// read as 6-column XYZ. Files these cannot read are listed with their error: in Debian's CGAL 5.5
// archive the .stl meshes, meshes/b9.ply (a point set: no faces), meshes/prim.off (more face
// lines than declared), points_3/kitten.off (an OFF point set) and points_3/triangles.xyz
// (9 columns).
//
// Loaded meshes and point sets are kept in memory (per file, thread-safe; core/memo.hpp).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/types.hpp"

namespace pcb {

enum class CatalogueKind { mesh, points };
const char* to_string(CatalogueKind k);

struct CatalogueEntry {
    std::string name;  // unique within its kind
    CatalogueKind kind = CatalogueKind::mesh;
    std::string file;      // relative to catalogue_dir(): "meshes/bunny00.off"
    size_t vertices = 0;   // vertices of a mesh, points of a point set
    size_t faces = 0;      // triangles of a mesh (after fan triangulation); 0 for point sets
    bool normals = false;  // a point set whose file carries normals
    std::string error;     // non-empty: our readers cannot read the file (counts are 0): the
                           // reader's message, naming the file relative to catalogue_dir()
    bool readable() const { return error.empty(); }
};

/// Names of the readable meshes, sorted. Taken from the index (extracting the catalogue on the
/// very first call). Never throws: empty when the archive is missing or cannot be extracted (any
/// name then validates, and loading it raises the catalogue's error naming the package).
std::vector<std::string> catalogue_names();

/// The constraint of a parameter naming a catalogue mesh: checked against catalogue_names() when
/// a value is validated, so registering such a parameter reads nothing.
Constraint catalogue_mesh_name();

/// The mesh names of a comma-separated list parameter ("bunny00, cow"), trimmed, in order; an
/// empty string gives none. Throws pcb::ManifestError "<who>: ..." for an empty entry, a repeated
/// name (unless `allow_repeats`) or a name the catalogue lacks (checked when the archive is
/// there: without it, loading the mesh names the package).
std::vector<std::string> catalogue_mesh_list(const std::string& list, const std::string& who,
                                             bool allow_repeats = false);

/// Every mesh and point set of the archive (readable or not), meshes first, each sorted by name.
/// Extracts and indexes on first use; throws pcb::Error naming the package when the archive is
/// missing.
std::vector<CatalogueEntry> catalogue_entries();

/// Path of the CGAL data archive in use.
std::string cgal_data_archive();

/// The extracted catalogue folder (<cache>/cgal-data), extracting and indexing when needed.
std::string catalogue_dir();

/// Path of the extracted mesh file. Throws pcb::Error naming the Debian package when the archive
/// is absent, or listing the known names for an unknown one.
std::string catalogue_mesh_path(const std::string& name);

/// The mesh, loaded once per process (thread-safe). Throws the reader's error for an unreadable
/// file.
std::shared_ptr<const Mesh> catalogue_mesh(const std::string& name);

/// Path of the extracted point-set file (names of kind points).
std::string catalogue_points_path(const std::string& name);

/// The point set (with normals when its file has them), loaded once per process (thread-safe).
std::shared_ptr<const Cloud> catalogue_points(const std::string& name);

}  // namespace pcb
