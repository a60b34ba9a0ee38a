// Anchor for bench_speed: CGAL 5.5 (Debian's libcgal-dev, over Eigen) on the operations of
// meshd's speed table, each with the library's standard setup, timed in-process, medians of
// 5 runs after a warm-up, ms:
//   implicit_step  Polygon_mesh_processing::smooth_shape, one iteration (implicit mean
//                  curvature flow: one sparse factorization and solve, as meshd's step)
//   harmonic       Surface_mesh_parameterization's Discrete_conformal_map_parameterizer_3
//                  (cotangent weights, the border fixed on a circle by arc length)
//   lscm           LSCM_parameterizer_3 (free border, two pinned vertices)
// The parameterizers start from the longest border. Only the benchmarks link CGAL.
//
// usage: cgal_ops implicit_step|harmonic|lscm MESH.obj   (prints "cgal OPERATION MS")
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/smooth_shape.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/Discrete_conformal_map_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/LSCM_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

typedef CGAL::Simple_cartesian<double> Kernel;
typedef CGAL::Surface_mesh<Kernel::Point_3> Mesh;
typedef boost::graph_traits<Mesh>::vertex_descriptor Vertex;
typedef boost::graph_traits<Mesh>::halfedge_descriptor Halfedge;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMP = CGAL::Surface_mesh_parameterization;

static double now_ms()
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

template <typename Parameterizer> static bool flatten(Mesh &m)
{
    Halfedge border = PMP::longest_border(m).first;
    auto uv = m.add_property_map<Vertex, Kernel::Point_2>("v:uv").first;
    SMP::Error_code err = SMP::parameterize(m, Parameterizer(), border, uv);
    m.remove_property_map(uv);
    return err == SMP::OK;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: cgal_ops implicit_step|harmonic|lscm MESH.obj\n");
        return 2;
    }
    const char *op = argv[1];
    Mesh input;
    if (!CGAL::IO::read_polygon_mesh(argv[2], input)) {
        std::fprintf(stderr, "cgal_ops: cannot read %s\n", argv[2]);
        return 1;
    }
    std::vector<double> ms;
    for (int i = 0; i < 6; i++) {
        Mesh m = input;
        double t0 = now_ms();
        bool ok = true;
        if (!std::strcmp(op, "implicit_step"))
            PMP::smooth_shape(m, 1e-4, CGAL::parameters::number_of_iterations(1));
        else if (!std::strcmp(op, "harmonic"))
            ok = flatten<SMP::Discrete_conformal_map_parameterizer_3<Mesh>>(m);
        else if (!std::strcmp(op, "lscm"))
            ok = flatten<SMP::LSCM_parameterizer_3<Mesh>>(m);
        else {
            std::fprintf(stderr, "cgal_ops: unknown operation %s\n", op);
            return 2;
        }
        if (!ok) {
            std::fprintf(stderr, "cgal_ops: %s failed on %s\n", op, argv[2]);
            return 1;
        }
        if (i > 0) ms.push_back(now_ms() - t0);
    }
    std::sort(ms.begin(), ms.end());
    std::printf("cgal %s %.2f\n", op, ms[ms.size() / 2]);
    return 0;
}
