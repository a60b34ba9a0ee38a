// Anchor for bench_isotropic: CGAL 5.5's isotropic remeshing (Polygon_mesh_processing::
// isotropic_remeshing, Botsch and Kobbelt's scheme) on the same mesh with the same target
// edge length, iterations and sharp edges (detect_sharp_edges at the same feature angle,
// constrained and relaxed along their polylines, as meshd keeps its features). Prints the
// time of feature detection + remeshing, the median of 3 runs on fresh copies, in ms, and
// writes the last result for bench_isotropic --compare to measure like meshd's. Only the
// benchmarks link CGAL; meshd never does.
//
// usage: cgal_remesh MESH.obj EDGE_LENGTH ITERATIONS FEATURE_ANGLE OUT.obj
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

typedef CGAL::Exact_predicates_inexact_constructions_kernel Kernel;
typedef CGAL::Surface_mesh<Kernel::Point_3> Mesh;
typedef boost::graph_traits<Mesh>::edge_descriptor Edge;
namespace PMP = CGAL::Polygon_mesh_processing;

static double now_ms()
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        std::fprintf(stderr, "usage: cgal_remesh MESH.obj EDGE_LENGTH ITERATIONS FEATURE_ANGLE OUT.obj\n");
        return 2;
    }
    const double length = std::atof(argv[2]), angle = std::atof(argv[4]);
    const unsigned iterations = (unsigned)std::atoi(argv[3]);
    Mesh input;
    if (!CGAL::IO::read_polygon_mesh(argv[1], input) || faces(input).empty()) {
        std::printf("cgal_remesh: %s: CGAL cannot read it as one polygon mesh (non-manifold?)\n", argv[1]);
        return 1;
    }
    PMP::triangulate_faces(input);
    std::vector<double> ms;
    Mesh m;
    for (int run = 0; run < 3; run++) {
        m = input;
        double t0 = now_ms();
        auto eif = get(CGAL::edge_is_feature, m);
        PMP::detect_sharp_edges(m, angle, eif);
        PMP::isotropic_remeshing(faces(m), length, m,
                                 CGAL::parameters::number_of_iterations(iterations)
                                     .edge_is_constrained_map(eif)
                                     .relax_constraints(true));
        ms.push_back(now_ms() - t0);
    }
    m.collect_garbage();
    if (!CGAL::IO::write_polygon_mesh(argv[5], m, CGAL::parameters::stream_precision(17))) {
        std::fprintf(stderr, "cgal_remesh: writing %s failed\n", argv[5]);
        return 1;
    }
    std::sort(ms.begin(), ms.end());
    std::printf("cgal_remesh %s: %zu vertices, %.1f ms\n", argv[1], (size_t)m.number_of_vertices(), ms[1]);
    return 0;
}
