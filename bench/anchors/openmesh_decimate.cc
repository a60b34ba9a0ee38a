// Anchor for bench_simplify: OpenMesh's quadric decimater (DecimaterT with ModQuadricT, the
// library's standard setup) bringing a mesh to a face count, timed (initialize +
// decimate), its result written as OBJ for bench_simplify --compare to measure with meshd's
// sampled distance. Built against Debian's libopenmesh-dev (OpenMesh 9); only the
// benchmarks link it, never meshd.
//
// usage: openmesh_decimate IN.obj FACES OUT.obj
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

typedef OpenMesh::TriMesh_ArrayKernelT<> Mesh;

int main(int argc, char **argv)
{
    if (argc != 4) {
        std::fprintf(stderr, "usage: openmesh_decimate IN.obj FACES OUT.obj\n");
        return 2;
    }
    size_t faces = std::strtoul(argv[2], nullptr, 10);
    std::vector<double> ms;
    Mesh result;
    for (int run = 0; run < 3; run++) {
        Mesh mesh;
        if (!OpenMesh::IO::read_mesh(mesh, argv[1])) {
            std::fprintf(stderr, "openmesh_decimate: cannot read %s\n", argv[1]);
            return 1;
        }
        auto t0 = std::chrono::steady_clock::now();
        OpenMesh::Decimater::DecimaterT<Mesh> dec(mesh);
        OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
        dec.add(quadric);
        dec.initialize();
        dec.decimate_to_faces(0, faces);
        mesh.garbage_collection();
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        result = mesh;
    }
    std::sort(ms.begin(), ms.end());
    std::printf("OpenMesh quadric decimater: %s %zu faces in %.1f ms (median of 3)\n", argv[1],
                (size_t)result.n_faces(), ms[1]);
    return OpenMesh::IO::write_mesh(result, argv[3]) ? 0 : 1;
}
