// Anchor for bench_geodesic: CGAL 5.5's heat method (Heat_method_3, Eigen's SimplicialLDLT)
// on the same meshes and sources, so the README's figures compare like with like: the
// precomputation (its constructor), a first query, and a second query from another source
// on the same object, medians of 5 runs, ms. Only the benchmarks link CGAL; meshd never does.
//
// usage: cgal_heat MESH_DIR
#include <CGAL/Heat_method_3/Surface_mesh_geodesic_distances_3.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

typedef CGAL::Simple_cartesian<double> Kernel;
typedef CGAL::Surface_mesh<Kernel::Point_3> Mesh;
typedef boost::graph_traits<Mesh>::vertex_descriptor Vertex;

static double now_ms()
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

static double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

template <typename Mode> static void bench(const Mesh &m, const char *name, const char *mode)
{
    std::vector<double> pre, first, again;
    for (int i = 0; i < 5; i++) {
        auto dist = const_cast<Mesh &>(m).add_property_map<Vertex, double>("v:heat", 0).first;
        double t0 = now_ms();
        CGAL::Heat_method_3::Surface_mesh_geodesic_distances_3<Mesh, Mode> hm(m);
        double t1 = now_ms();
        hm.add_source(*vertices(m).first);
        hm.estimate_geodesic_distances(dist);
        double t2 = now_ms();
        hm.clear_sources();
        hm.add_source(Vertex(static_cast<Mesh::size_type>(num_vertices(m) / 2)));
        hm.estimate_geodesic_distances(dist);
        double t3 = now_ms();
        pre.push_back(t1 - t0), first.push_back(t2 - t1), again.push_back(t3 - t2);
        const_cast<Mesh &>(m).remove_property_map(dist);
    }
    std::printf("%-20s %-10s %8zu %12.1f %9.1f %9.1f\n", name, mode, (size_t)num_vertices(m), median(pre),
                median(first), median(again));
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: cgal_heat MESH_DIR\n");
        return 2;
    }
    std::printf("CGAL %s heat method, medians of 5 runs, ms\n", CGAL_STR(CGAL_VERSION));
    std::printf("%-20s %-10s %8s %12s %9s %9s\n", "mesh", "mode", "vertices", "precompute", "query", "again");
    for (const char *name : {"spot.obj", "fandisk.obj", "stanford-bunny.obj", "face.obj", "armadillo.obj"}) {
        Mesh m;
        std::string path = std::string(argv[1]) + "/" + name;
        if (!CGAL::IO::read_polygon_mesh(path, m) || !CGAL::is_triangle_mesh(m)) {
            std::printf("%-20s (not read, skipped)\n", name);
            continue;
        }
        // CGAL throws where its factorization fails (the robustness the README compares)
        try {
            bench<CGAL::Heat_method_3::Direct>(m, name, "direct");
        } catch (const std::exception &e) {
            std::printf("%-20s %-10s fails: %.60s\n", name, "direct", e.what());
        }
        try {
            bench<CGAL::Heat_method_3::Intrinsic_Delaunay>(m, name, "idt");
        } catch (const std::exception &e) {
            std::printf("%-20s %-10s fails: %.60s\n", name, "idt", e.what());
        }
        std::fflush(stdout);
    }
    return 0;
}
