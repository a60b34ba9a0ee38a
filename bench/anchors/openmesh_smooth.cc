// Anchor for bench_speed: OpenMesh 9's JacobiLaplaceSmootherT (Debian's libopenmesh-dev),
// 10 explicit C0 steps, timed from the smoother's construction (its weights included),
// medians of 7 runs, ms: uniform weights moving the whole vertex (Tangential_and_Normal),
// and cotangent weights, which OpenMesh gives only to its Normal component (its weighting
// is private: the cotan row moves vertices along their normals). Only the benchmarks link
// OpenMesh.
//
// usage: openmesh_smooth explicit_uniform|explicit_cotan MESH.obj
//        (prints "openmesh OPERATION MS", as cgal_ops does)
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Smoother/JacobiLaplaceSmootherT.hh>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

typedef OpenMesh::TriMesh_ArrayKernelT<> Mesh;
typedef OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh> Smoother;

static double run(const Mesh &input, bool cotan)
{
    std::vector<double> ms;
    for (int i = 0; i < 8; i++) {
        Mesh mesh = input;
        auto t0 = std::chrono::steady_clock::now();
        Smoother smoother(mesh);
        smoother.initialize(cotan ? Smoother::Normal : Smoother::Tangential_and_Normal, Smoother::C0);
        smoother.smooth(10);
        double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (i > 0) ms.push_back(t); /* the first run warms the allocator */
    }
    std::sort(ms.begin(), ms.end());
    return ms[ms.size() / 2];
}

int main(int argc, char **argv)
{
    bool uniform = argc == 3 && !std::strcmp(argv[1], "explicit_uniform");
    if (argc != 3 || (!uniform && std::strcmp(argv[1], "explicit_cotan"))) {
        std::fprintf(stderr, "usage: openmesh_smooth explicit_uniform|explicit_cotan MESH.obj\n");
        return 2;
    }
    Mesh mesh;
    if (!OpenMesh::IO::read_mesh(mesh, argv[2])) {
        std::fprintf(stderr, "openmesh_smooth: cannot read %s\n", argv[2]);
        return 1;
    }
    std::printf("openmesh %s %.2f\n", argv[1], run(mesh, !uniform));
    return 0;
}
