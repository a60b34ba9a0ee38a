// draco: the Draco reader and writer (see draco.h), the project's only C++.
//
// Everything Draco allocates lives in RAII objects that this file owns; the meshd mesh
// being built is held by a guard that frees it on any early return or exception. Each
// extern "C" entry point catches every exception (std::bad_alloc from a huge count in a
// corrupt file, anything else) and turns it into a status, so none crosses into C.
#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/core/encoder_buffer.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <set>
#include <stdatomic.h>  // C++23: run.h's atomic_int, outside the extern "C" below
#include <string>
#include <utility>
#include <vector>

extern "C" {
#include "alloc.h"
#include "io/draco.h"
#include "io/points.h"
}

namespace {

enum class Kind { position, texcoord, normal, uv, generic, vertex_id };

const char *const kReserved[] = {"position", "texcoord", "vertex_id"};

bool reserved_name(const char *name)
{
    for (const char *r : kReserved)
        if (std::strcmp(name, r) == 0) return true;
    return false;
}

Kind field_kind(const meshd_field &f)
{
    if (f.dims == 3 && std::strcmp(f.name, "normal") == 0) return Kind::normal;
    if (f.dims == 2 && std::strcmp(f.name, "uv") == 0) return Kind::uv;
    return Kind::generic;
}

const char *kind_type(Kind k)
{
    switch (k) {
    case Kind::position: return "POSITION";
    case Kind::texcoord:
    case Kind::uv: return "TEX_COORD";
    case Kind::normal: return "NORMAL";
    default: return "GENERIC";
    }
}

struct Slot {
    const char *name;
    Kind kind;
    long field;  // index into vertex_fields, -1 for position, texcoord, vertex_id
    uint32_t dims;
};

// The attributes in writing order; their position in the vector is their unique id.
std::vector<Slot> layout(const meshd_mesh *m, bool vertex_id)
{
    std::vector<Slot> s;
    s.push_back({"position", Kind::position, -1, 3});
    if (m->texcoords && m->face_texcoords) s.push_back({"texcoord", Kind::texcoord, -1, 2});
    for (size_t i = 0; i < m->vertex_fields.count; i++) {
        const meshd_field &f = m->vertex_fields.items[i];
        if (reserved_name(f.name)) continue;
        s.push_back({f.name, field_kind(f), (long)i, f.dims});
    }
    if (vertex_id) s.push_back({"vertex_id", Kind::vertex_id, -1, 1});
    return s;
}

// Owns a meshd mesh until released.
struct MeshGuard {
    meshd_mesh *m = nullptr;
    ~MeshGuard() { meshd_mesh_free(m); }
    meshd_mesh *release()
    {
        meshd_mesh *r = m;
        m = nullptr;
        return r;
    }
};

// ---- reading ----

const char *type_name(draco::GeometryAttribute::Type t)
{
    switch (t) {
    case draco::GeometryAttribute::POSITION: return "position";
    case draco::GeometryAttribute::NORMAL: return "normal";
    case draco::GeometryAttribute::COLOR: return "color";
    case draco::GeometryAttribute::TEX_COORD: return "texcoord";
    case draco::GeometryAttribute::GENERIC: return "generic";
    default: return "attribute";
    }
}

std::string metadata_name(const draco::Mesh &dm, int att_id)
{
    const draco::AttributeMetadata *md = dm.GetAttributeMetadataByAttributeId(att_id);
    std::string name;
    if (md && md->GetEntryString("name", &name) && !name.empty() && name.size() < 256 &&
        name.find('\0') == std::string::npos)
        return name;
    return std::string();
}

// The value index of point p in attribute a, or UINT32_MAX when a's map does not cover p
// (PointAttribute::mapped_index does not check; a corrupt file must not make us read past).
uint32_t value_of(const draco::PointAttribute *a, uint32_t p)
{
    if (!a->is_mapping_identity() && p >= a->indices_map_size()) return UINT32_MAX;
    return a->mapped_index(draco::PointIndex(p)).value();
}

// Value avi of attribute a as dims doubles. A DT_BOOL attribute holds bytes straight from
// the file and Draco's ConvertValue loads them as bool (undefined for any byte but 0 and 1,
// the sanitizer build traps): its components are read as bytes, nonzero meaning 1.
bool read_doubles(const draco::PointAttribute *a, draco::AttributeValueIndex avi, int dims, double *out)
{
    if (a->data_type() != draco::DT_BOOL) return a->ConvertValue<double>(avi, (int8_t)dims, out);
    const uint8_t *b = a->GetAddress(avi);
    for (int i = 0; i < dims; i++) {
        if (i >= a->num_components()) {
            out[i] = 0;
            continue;
        }
        if (!a->IsAddressValid(b + i)) return false;
        out[i] = b[i] != 0;
    }
    return true;
}

// The Draco header: "DRACO", major, minor, encoder type, method, flags (11 bytes).
meshd_status check_header(const unsigned char *b, size_t size, meshd_run *run)
{
    if (size < 5 || std::memcmp(b, "DRACO", 5) != 0)
        return meshd_fail(run, MESHD_E_INPUT, "Draco: no DRACO magic at byte 0 (not a Draco file)");
    if (size < 11)
        return meshd_fail(run, MESHD_E_INPUT,
                          "Draco: truncated header at byte %zu (the header has 11 bytes)", size);
    if (b[5] < 1 || b[5] > 2)
        return meshd_fail(run, MESHD_E_INPUT,
                          "Draco: unsupported bitstream version %u.%u at byte 5 (1.x and 2.x are read)",
                          b[5], b[6]);
    if (b[7] == 0)
        return meshd_fail(run, MESHD_E_INPUT,
                          "Draco: the file holds a point cloud, not a mesh (encoder type 0 at byte 7)");
    if (b[7] != 1)
        return meshd_fail(run, MESHD_E_INPUT, "Draco: unknown encoder type %u at byte 7", b[7]);
    return MESHD_OK;
}

meshd_status read_impl(const unsigned char *data, size_t size, const meshd_read_limits *limits,
                       bool points, meshd_mesh **out, meshd_run *run)
{
    meshd_status st = check_header(data, size, run);
    if (st) return st;

    draco::DecoderBuffer buf;
    buf.Init(reinterpret_cast<const char *>(data), size);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buf);
    if (!decoded.ok())
        return meshd_fail(run, MESHD_E_INPUT,
                          "Draco: corrupt or truncated data (the decoder stopped at byte %lld of %zu): %s",
                          (long long)buf.decoded_size(), size, decoded.status().error_msg());
    std::unique_ptr<draco::Mesh> dm = std::move(decoded).value();
    if (!dm) return meshd_fail(run, MESHD_E_INPUT, "Draco: the decoder returned no mesh");

    const int pos_id = dm->GetNamedAttributeId(draco::GeometryAttribute::POSITION);
    const draco::PointAttribute *pos = pos_id >= 0 ? dm->attribute(pos_id) : nullptr;
    if (!pos) return meshd_fail(run, MESHD_E_INPUT, "Draco: the mesh has no position attribute");
    if (pos->num_components() != 3)
        return meshd_fail(run, MESHD_E_INPUT,
                          "Draco: the position attribute has %d components (3 expected)",
                          pos->num_components());
    const size_t np = dm->num_points(), nf_in = dm->num_faces(), nvals = pos->size();
    if (nf_in == 0) return meshd_fail(run, MESHD_E_INPUT, "Draco: the mesh has no faces");

    // meshd's own files carry vertex_id: the points of one written vertex (split by the
    // coder at seams or non-manifold vertices) become that vertex again, in its order
    int vid_id = -1;
    for (int id = 0; !points && id < dm->num_attributes(); id++) {
        const draco::PointAttribute *a = dm->attribute(id);
        if (a && a->attribute_type() == draco::GeometryAttribute::GENERIC && a->num_components() == 1 &&
            a->data_type() >= draco::DT_INT8 && a->data_type() <= draco::DT_UINT64 &&
            metadata_name(*dm, id) == "vertex_id") {
            vid_id = id;
            break;
        }
    }
    const draco::PointAttribute *vid = vid_id >= 0 ? dm->attribute(vid_id) : nullptr;

    // the points faces reference, and the key that names their vertex: the vertex_id, else
    // the position value
    std::vector<char> value_used(nvals, 0);
    std::vector<std::pair<int64_t, uint32_t>> keyed;  // (key, point)
    std::vector<char> point_used(np, 0);
    for (size_t f = 0; f < nf_in; f++) {
        if ((st = meshd_run_poll(run, f, 2 * nf_in))) return st;
        const draco::Mesh::Face &face = dm->face(draco::FaceIndex((uint32_t)f));
        for (int k = 0; k < 3; k++) {
            const uint32_t p = face[k].value();
            if (p >= np)
                return meshd_fail(run, MESHD_E_INPUT, "Draco: face %zu: point %u out of range (%zu points)",
                                  f, p, np);
            const uint32_t v = value_of(pos, p);
            if (v >= nvals)
                return meshd_fail(run, MESHD_E_INPUT,
                                  "Draco: point %u: position value %u out of range (%zu values)", p, v, nvals);
            value_used[v] = 1;
            if (point_used[p]) continue;
            point_used[p] = 1;
            int64_t key = points ? p : v;
            if (vid) {
                const uint32_t avi = value_of(vid, p);
                if (avi >= vid->size() || !vid->ConvertValue<int64_t>(draco::AttributeValueIndex(avi), 1, &key))
                    return meshd_fail(run, MESHD_E_INPUT, "Draco: point %u has no vertex_id", p);
            }
            keyed.push_back({key, p});
        }
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<int64_t> vertex_of(np, -1);  // per point
    std::vector<uint32_t> first_point;       // per vertex: its lowest-keyed point
    for (size_t i = 0; i < keyed.size(); i++) {
        if (i == 0 || keyed[i].first != keyed[i - 1].first) first_point.push_back(keyed[i].second);
        vertex_of[keyed[i].second] = (int64_t)first_point.size() - 1;
    }
    // a vertex only faces that repeat a vertex use (they are dropped below) is no vertex:
    // keep the vertices of the other faces, in their order
    std::vector<char> kept_vertex(first_point.size(), 0);
    for (size_t f = 0; f < nf_in; f++) {
        const draco::Mesh::Face &face = dm->face(draco::FaceIndex((uint32_t)f));
        const int64_t a = vertex_of[face[0].value()], b = vertex_of[face[1].value()],
                      c = vertex_of[face[2].value()];
        if (a != b && b != c && a != c) kept_vertex[a] = kept_vertex[b] = kept_vertex[c] = 1;
    }
    std::vector<int64_t> renumber(first_point.size(), -1);
    size_t only_in_dropped = 0;
    for (size_t v = 0, w = 0; v < first_point.size(); v++) {
        if (!kept_vertex[v]) {
            only_in_dropped++;
            continue;
        }
        renumber[v] = (int64_t)w;
        first_point[w++] = first_point[v];
    }
    first_point.resize(first_point.size() - only_in_dropped);
    for (size_t p = 0; p < np; p++)
        if (vertex_of[p] >= 0) vertex_of[p] = renumber[vertex_of[p]];
    const size_t nv = first_point.size();
    size_t unused_values = 0;
    for (size_t v = 0; v < nvals; v++) unused_values += !value_used[v];
    if (nv > INT32_MAX || nf_in > INT32_MAX)
        return meshd_fail(run, MESHD_E_LIMIT, "Draco: %zu vertices and %zu faces do not fit int32 indices",
                          nv, nf_in);
    if (limits && limits->max_vertices && nv > limits->max_vertices)
        return meshd_fail(run, MESHD_E_LIMIT, "Draco: %zu vertices, over the limit of %zu",
                          nv, limits->max_vertices);

    // faces, dropping those whose corners share a vertex
    std::vector<int32_t> faces;
    faces.reserve(3 * nf_in);
    std::vector<uint32_t> face_src;  // the Draco face of each kept face
    face_src.reserve(nf_in);
    for (size_t f = 0; f < nf_in; f++) {
        const draco::Mesh::Face &face = dm->face(draco::FaceIndex((uint32_t)f));
        int32_t c[3];
        for (int k = 0; k < 3; k++) c[k] = (int32_t)vertex_of[face[k].value()];
        if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
        faces.insert(faces.end(), c, c + 3);
        face_src.push_back((uint32_t)f);
    }
    const size_t nf = face_src.size();
    if (nf == 0)
        return meshd_fail(run, MESHD_E_INPUT, "Draco: no faces left (all %zu repeat a vertex)", nf_in);
    if (limits && limits->max_faces && nf > limits->max_faces)
        return meshd_fail(run, MESHD_E_LIMIT, "Draco: %zu faces, over the limit of %zu", nf,
                          limits->max_faces);

    MeshGuard g;
    if (!(g.m = meshd_mesh_create(nv, nf, run))) return MESHD_E_NOMEM;
    meshd_mesh *m = g.m;
    m->unreferenced_vertices = unused_values + only_in_dropped;
    m->dropped_faces = nf_in - nf;
    std::memcpy(m->faces, faces.data(), 3 * nf * sizeof(int32_t));
    for (size_t v = 0; v < nv; v++) {
        double *x = m->positions + 3 * v;
        const draco::AttributeValueIndex avi(value_of(pos, first_point[v])); // checked above
        if (!read_doubles(pos, avi, 3, x))
            return meshd_fail(run, MESHD_E_INPUT, "Draco: position value %u cannot be read", avi.value());
        // a float64 attribute can hold more than meshd writes back (float32 positions)
        if (!(std::fabs(x[0]) <= FLT_MAX && std::fabs(x[1]) <= FLT_MAX && std::fabs(x[2]) <= FLT_MAX))
            return meshd_fail(run, MESHD_E_INPUT,
                              "Draco: vertex %zu (position value %u) is not finite in float32", v,
                              avi.value());
    }

    // the per-corner texcoords: the first TEX_COORD with 2+ components not named "uv"
    int tc_id = -1;
    for (int i = 0; i < dm->NumNamedAttributes(draco::GeometryAttribute::TEX_COORD); i++) {
        const int id = dm->GetNamedAttributeId(draco::GeometryAttribute::TEX_COORD, i);
        if (id >= 0 && dm->attribute(id)->num_components() >= 2 && metadata_name(*dm, id) != "uv") {
            tc_id = id;
            break;
        }
    }
    if (tc_id >= 0) {
        const draco::PointAttribute *tc = dm->attribute(tc_id);
        const size_t ntc = tc->size();
        if (ntc == 0 || ntc > INT32_MAX)
            return meshd_fail(run, MESHD_E_INPUT, "Draco: texture coordinate attribute with %zu values", ntc);
        m->texcoords = (double *)meshd_malloc_array(ntc, 2 * sizeof(double));
        m->face_texcoords = (int32_t *)meshd_malloc_array(nf, 3 * sizeof(int32_t));
        if (!m->texcoords || !m->face_texcoords)
            return meshd_fail(run, MESHD_E_NOMEM, "Draco: texture coordinates for %zu faces", nf);
        m->texcoord_count = ntc;
        for (size_t i = 0; i < ntc; i++) {
            double uv[2];
            if (!read_doubles(tc, draco::AttributeValueIndex((uint32_t)i), 2, uv) ||
                !std::isfinite(uv[0]) || !std::isfinite(uv[1]))
                return meshd_fail(run, MESHD_E_INPUT, "Draco: texture coordinate %zu is not finite", i);
            m->texcoords[2 * i] = uv[0];
            m->texcoords[2 * i + 1] = uv[1];
        }
        for (size_t f = 0; f < nf; f++) {
            const draco::Mesh::Face &face = dm->face(draco::FaceIndex(face_src[f]));
            for (int k = 0; k < 3; k++) {
                const uint32_t t = value_of(tc, face[k].value());
                if (t >= ntc)
                    return meshd_fail(run, MESHD_E_INPUT,
                                      "Draco: face %u: texture coordinate %u out of range", face_src[f], t);
                m->face_texcoords[3 * f + k] = (int32_t)t;
            }
        }
    }

    // every other attribute: a vertex field, valued at the vertex's first point
    std::set<std::string> names;
    for (int id = 0; id < dm->num_attributes(); id++) {
        if ((st = meshd_run_poll(run, nf_in + (size_t)id * nf_in / (size_t)dm->num_attributes(),
                                 2 * nf_in)))
            return st;
        if (id == pos_id || id == tc_id || id == vid_id) continue;
        const draco::PointAttribute *a = dm->attribute(id);
        if (!a || a->num_components() < 1) continue;
        std::string name = metadata_name(*dm, id);
        if (name.empty()) {
            name = type_name(a->attribute_type());
            if (a->attribute_type() != draco::GeometryAttribute::NORMAL &&
                a->attribute_type() != draco::GeometryAttribute::COLOR)
                name += "_" + std::to_string(a->unique_id());
        }
        if (!names.insert(name).second) {
            name += "_" + std::to_string(a->unique_id());
            if (!names.insert(name).second) continue;
        }
        const uint32_t dims = (uint32_t)a->num_components();
        double *d = meshd_mesh_add_field(m, false, name.c_str(), dims, run);
        if (!d) return MESHD_E_NOMEM;
        for (size_t v = 0; v < nv; v++) {
            const draco::AttributeValueIndex avi(value_of(a, first_point[v]));
            if (avi.value() >= a->size() || !read_doubles(a, avi, (int)dims, d + (size_t)dims * v))
                return meshd_fail(run, MESHD_E_INPUT, "Draco: attribute %s: point %u has no value",
                                  name.c_str(), first_point[v]);
        }
    }
    *out = g.release();
    return MESHD_OK;
}

// ---- writing ----

// How a field's values can be stored: integers as int32 (entropy-coded), wide integers as
// float64 (exact), finite values as float32 (quantizable), other values (inf, nan, beyond
// float32) as float32 unquantized.
enum class Values { integers, wide_integers, finite, other };

// libdraco 1.5's integer coder sizes a frequency table by its largest symbol (a residual of
// the prediction, a few times the largest magnitude): a 900-vertex mesh whose id field went
// up to 1e9 took 3.9 GB and 12 s to write, and values near 2^31 threw. Integers beyond 2^20
// (a table of at most tens of MB), up to 2^53, are stored as float64 instead, as exact
// (larger doubles are integers too, but as numbers, float32 like the rest). vertex_id stays
// int32 (the reader requires it): its values are below the vertex count, so its table is
// in proportion to the mesh.
const double kMaxCodedInteger = 1 << 20;

Values classify(const double *x, size_t n)
{
    bool ints = true, wide = false;
    for (size_t i = 0; i < n; i++) {
        if (!std::isfinite(x[i]) || std::fabs(x[i]) > FLT_MAX) return Values::other;
        if (ints && (x[i] != std::floor(x[i]) || std::fabs(x[i]) > 0x1p53)) ints = false;
        if (std::fabs(x[i]) > kMaxCodedInteger) wide = true;
    }
    if (!ints) return Values::finite;
    return wide ? Values::wide_integers : Values::integers;
}

draco::DataType data_type(Values how)
{
    switch (how) {
    case Values::integers: return draco::DT_INT32;
    case Values::wide_integers: return draco::DT_FLOAT64;
    default: return draco::DT_FLOAT32;
    }
}

// Whether Draco can quantize these values: its quantizer works in float on the largest
// per-component range, and a range that overflows float (values near +-FLT_MAX) makes it
// compute garbage and crash; such values are stored unquantized.
bool quantizable(const double *x, size_t n, uint32_t dims)
{
    for (uint32_t k = 0; k < dims; k++) {
        double lo = HUGE_VAL, hi = -HUGE_VAL;
        for (size_t i = k; i < n; i += dims) lo = std::min(lo, x[i]), hi = std::max(hi, x[i]);
        if (n > 0 && !(hi - lo <= 1e37)) return false;
    }
    return true;
}

// Whether quantizing to bits keeps a field's typical values apart: Draco spreads its levels
// evenly over [min, max], so one outlier (a capped distortion of 1e12 on a degenerate uv
// triangle) made every ordinary value the same level (25,902 values decoded to 4). When one
// step is wider than the middle half of the values (their interquartile range), the field
// is written unquantized, exact to float32; a coarse draco_qp alone never does that.
bool quantization_resolves(const double *x, size_t n, int bits)
{
    if (n < 2) return true;
    double lo = x[0], hi = x[0];
    for (size_t i = 1; i < n; i++) lo = std::min(lo, x[i]), hi = std::max(hi, x[i]);
    if (hi == lo) return true;
    std::vector<double> v(x, x + n);
    std::nth_element(v.begin(), v.begin() + n / 4, v.end());
    const double q1 = v[n / 4];
    std::nth_element(v.begin(), v.begin() + 3 * n / 4, v.end());
    const double q3 = v[3 * n / 4];
    const double step = (hi - lo) / (double)((1u << bits) - 1);
    return step <= q3 - q1;
}

bool unit_vectors(const double *x, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        const double l = std::sqrt(x[3 * i] * x[3 * i] + x[3 * i + 1] * x[3 * i + 1] +
                                   x[3 * i + 2] * x[3 * i + 2]);
        if (!(std::fabs(l - 1) <= 1e-3)) return false;
    }
    return true;
}

// The quantization bits of an attribute, 0 for exact values: the rules both writers (.drc
// and glTF's Draco primitives) share. Texture coordinates stay exact (a seam must meet
// itself); normals are quantized when they are unit vectors.
int quantization(Kind kind, Values how, const double *x, size_t n, uint32_t dims, int qp)
{
    if (qp == 0 || how != Values::finite || kind == Kind::texcoord || kind == Kind::uv) return 0;
    if (kind == Kind::normal && !unit_vectors(x, n / 3)) return 0;
    if (!quantizable(x, n, dims)) return 0;
    if (kind == Kind::generic && !quantization_resolves(x, n, qp)) return 0;
    return qp;
}

draco::GeometryAttribute::Type draco_type(Kind k)
{
    switch (k) {
    case Kind::position: return draco::GeometryAttribute::POSITION;
    case Kind::normal: return draco::GeometryAttribute::NORMAL;
    case Kind::texcoord:
    case Kind::uv: return draco::GeometryAttribute::TEX_COORD;
    default: return draco::GeometryAttribute::GENERIC;
    }
}

// Add an attribute of nvalues values of dims components (of type DT_INT32, DT_FLOAT64 or
// DT_FLOAT32) to dm, point p taking value map[p] (value p when map is null), named by
// metadata.
int add_attribute(draco::Mesh &dm, Kind kind, uint32_t dims, draco::DataType type, const double *x,
                  size_t nvalues, const uint32_t *map, const char *name)
{
    const size_t n = nvalues * dims;
    std::unique_ptr<draco::PointAttribute> pa(new draco::PointAttribute());
    pa->Init(draco_type(kind), (int8_t)dims, type, false, nvalues);
    if (type == draco::DT_INT32) {
        std::vector<int32_t> v(n);
        for (size_t i = 0; i < n; i++) v[i] = x ? (int32_t)x[i] : (int32_t)i;  // no x: the index
        pa->buffer()->Write(0, v.data(), n * sizeof(int32_t));
    } else if (type == draco::DT_FLOAT64) {
        pa->buffer()->Write(0, x, n * sizeof(double));
    } else {
        std::vector<float> v(x, x + n);
        pa->buffer()->Write(0, v.data(), n * sizeof(float));
    }
    if (map) {
        const uint32_t np = dm.num_points();
        pa->SetExplicitMapping(np);
        for (uint32_t p = 0; p < np; p++)
            pa->SetPointMapEntry(draco::PointIndex(p), draco::AttributeValueIndex(map[p]));
    }
    const int id = dm.AddAttribute(std::move(pa));
    if (id >= 0 && name) {
        std::unique_ptr<draco::AttributeMetadata> md(new draco::AttributeMetadata());
        md->AddEntryString("name", name);
        dm.AddAttributeMetadata(id, std::move(md));
    }
    return id;
}

// The faces of dm from the points of each corner.
meshd_status set_faces(draco::Mesh &dm, size_t np, size_t nf, const meshd_mesh *m, const meshd_points *pts,
                       const uint32_t *corners, meshd_run *run)
{
    dm.set_num_points((uint32_t)np);
    dm.SetNumFaces(nf);
    meshd_status st;
    for (size_t f = 0; f < nf; f++) {
        if ((f & 0xffff) == 0 && (st = meshd_run_poll(run, f, nf))) return st;
        draco::Mesh::Face face;
        for (int k = 0; k < 3; k++)
            face[k] = draco::PointIndex(corners ? corners[3 * f + k] : meshd_points_corner(pts, m, 3 * f + k));
        dm.SetFace(draco::FaceIndex((uint32_t)f), face);
    }
    return MESHD_OK;
}

// libdraco 1.5's edgebreaker coder carries at most 129 attributes: with more its files do
// not decode, and from about 255 its encoder crashes. The sequential coder has no such
// limit (1,000 checked), so a mesh with more attributes is written with it whatever
// draco_cl says.
const int kEdgebreakerMaxAttributes = 128;
// A Draco attribute's component count is an int8_t.
const uint32_t kMaxComponents = 127;

meshd_status encode(const draco::Mesh &dm, const std::vector<std::pair<int, int>> &quantize,
                    const meshd_draco_options *o, draco::EncoderBuffer *out, meshd_run *run)
{
    draco::ExpertEncoder enc(dm);
    const int speed = dm.num_attributes() > kEdgebreakerMaxAttributes ? MESHD_DRACO_CL_MAX
                                                                       : MESHD_DRACO_CL_MAX - o->compression_level;
    enc.SetSpeedOptions(speed, speed);
    for (const auto &q : quantize) enc.SetAttributeQuantization(q.first, q.second);
    const draco::Status s = enc.EncodeToBuffer(out);
    if (!s.ok()) return meshd_fail(run, MESHD_E_INTERNAL, "Draco: encoding failed: %s", s.error_msg());
    return MESHD_OK;
}

// Owns the points of a mesh.
struct PointsGuard {
    meshd_points p{};
    ~PointsGuard() { meshd_points_free(&p); }
};

meshd_status encode_impl(const meshd_mesh *m, const meshd_draco_options *o,
                         draco::EncoderBuffer *out, meshd_run *run)
{
    const size_t nv = m->vertex_count, nf = m->face_count;
    if (nf == 0) return meshd_fail(run, MESHD_E_INPUT, "Draco: the mesh has no faces");
    if (nv > INT32_MAX || nf > INT32_MAX / 3)
        return meshd_fail(run, MESHD_E_INPUT, "Draco: %zu vertices and %zu faces are too many", nv, nf);
    meshd_status st;
    PointsGuard pg;
    if ((st = meshd_points_make(m, &pg.p, run))) return st;
    const meshd_points *pts = &pg.p;

    draco::Mesh dm;
    if ((st = set_faces(dm, pts->count, nf, m, pts, nullptr, run))) return st;

    std::vector<std::pair<int, int>> quantize;  // attribute id, bits
    for (const Slot &s : layout(m, o->vertex_id)) {
        if (s.dims > kMaxComponents)
            return meshd_fail(run, MESHD_E_INPUT,
                              "Draco: field %s has %u components, over the %u a Draco attribute holds "
                              "(ply and json carry it)", s.name, s.dims, kMaxComponents);
        const double *src = nullptr;  // vertex_id: none, the values are the indices
        size_t nvalues = nv;
        if (s.kind == Kind::position) src = m->positions;
        if (s.kind == Kind::texcoord) src = m->texcoords, nvalues = m->texcoord_count;
        if (s.field >= 0) src = m->vertex_fields.items[s.field].data;
        const size_t n = nvalues * s.dims;

        Values how = src ? classify(src, n) : Values::integers;
        if (s.kind == Kind::position && how == Values::other)
            return meshd_fail(run, MESHD_E_INPUT, "Draco: a vertex position is not finite in float32");
        if (s.kind != Kind::generic && s.kind != Kind::vertex_id &&
            (how == Values::integers || how == Values::wide_integers))
            how = Values::finite;  // positions, normals, texcoords are float
        const uint32_t *map = s.kind == Kind::texcoord ? pts->texcoord : pts->vertex;
        const int id = add_attribute(dm, s.kind, s.dims, data_type(how), src, nvalues, map, s.name);
        if (id < 0) return meshd_fail(run, MESHD_E_INTERNAL, "Draco: adding attribute %s failed", s.name);
        const int bits = quantization(s.kind, how, src, n, s.dims, o->quantization_bits);
        if (bits) quantize.push_back({id, bits});
    }
    return encode(dm, quantize, o, out, run);
}

Kind kind_of_type(const char *type)
{
    if (std::strcmp(type, "POSITION") == 0) return Kind::position;
    if (std::strcmp(type, "NORMAL") == 0) return Kind::normal;
    if (std::strcmp(type, "TEX_COORD") == 0) return Kind::texcoord;
    return Kind::generic;
}

meshd_status encode_points_impl(size_t np, const uint32_t *corners, size_t nf, meshd_draco_point_attribute *attrs,
                                size_t nattrs, const meshd_draco_options *o, draco::EncoderBuffer *out,
                                size_t *decoded_points, size_t *decoded_faces, meshd_run *run)
{
    if (nf == 0 || np == 0) return meshd_fail(run, MESHD_E_INPUT, "Draco: the mesh has no faces");
    if (np > INT32_MAX || nf > INT32_MAX / 3)
        return meshd_fail(run, MESHD_E_INPUT, "Draco: %zu points and %zu faces are too many", np, nf);
    meshd_status st;
    draco::Mesh dm;
    if ((st = set_faces(dm, np, nf, nullptr, nullptr, corners, run))) return st;
    std::vector<std::pair<int, int>> quantize;
    std::vector<double> x;
    for (size_t i = 0; i < nattrs; i++) {
        const meshd_draco_point_attribute &a = attrs[i];
        const Kind kind = kind_of_type(a.type);
        x.assign(a.values, a.values + np * a.dims);
        Values how = classify(x.data(), x.size());
        if (how != Values::other && kind != Kind::generic) how = Values::finite;
        // float32 always (glTF's accessors here are float); integers stay exact
        const int id = add_attribute(dm, kind, a.dims, draco::DT_FLOAT32, x.data(), np, nullptr, nullptr);
        if (id != (int)i) return meshd_fail(run, MESHD_E_INTERNAL, "Draco: adding attribute %zu failed", i);
        const int bits = quantization(kind, how, x.data(), x.size(), a.dims, o->quantization_bits);
        if (bits) quantize.push_back({id, bits});
    }
    if ((st = encode(dm, quantize, o, out, run))) return st;

    // decode it again: what a loader will see (edgebreaker splits non-manifold vertices and
    // moves quantized values; the accessors declare the decoded count and range)
    draco::DecoderBuffer buf;
    buf.Init(out->data(), out->size());
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buf);
    if (!decoded.ok() || !decoded.value())
        return meshd_fail(run, MESHD_E_INTERNAL, "Draco: the encoded primitive does not decode");
    const std::unique_ptr<draco::Mesh> d = std::move(decoded).value();
    *decoded_points = d->num_points();
    *decoded_faces = d->num_faces();
    for (size_t i = 0; i < nattrs; i++) {
        meshd_draco_point_attribute &a = attrs[i];
        const draco::PointAttribute *pa = d->GetAttributeByUniqueId((uint32_t)i);
        if (!pa) return meshd_fail(run, MESHD_E_INTERNAL, "Draco: attribute %zu lost in the primitive", i);
        for (uint32_t k = 0; k < a.dims; k++) a.min[k] = FLT_MAX, a.max[k] = -FLT_MAX;
        for (uint32_t p = 0; p < d->num_points(); p++) {
            float v[4];
            if (!pa->ConvertValue<float>(pa->mapped_index(draco::PointIndex(p)), (int8_t)a.dims, v))
                return meshd_fail(run, MESHD_E_INTERNAL, "Draco: attribute %zu unreadable in the primitive", i);
            for (uint32_t k = 0; k < a.dims; k++) a.min[k] = std::min(a.min[k], v[k]), a.max[k] = std::max(a.max[k], v[k]);
        }
    }
    return MESHD_OK;
}

// The encoded bytes as meshd memory.
meshd_status copy_out(const draco::EncoderBuffer &buf, unsigned char **data, size_t *size, meshd_run *run)
{
    unsigned char *bytes = (unsigned char *)meshd_malloc(buf.size() ? buf.size() : 1);
    if (!bytes) return meshd_fail(run, MESHD_E_NOMEM, "Draco: %zu bytes of output", buf.size());
    std::memcpy(bytes, buf.data(), buf.size());
    *data = bytes;
    *size = buf.size();
    return MESHD_OK;
}

meshd_status caught(meshd_run *run, const char *what, bool nomem)
{
    return nomem ? meshd_fail(run, MESHD_E_NOMEM, "Draco: out of memory %s", what)
                 : meshd_fail(run, MESHD_E_INTERNAL, "Draco: unexpected error %s", what);
}

}  // namespace

extern "C" {

void meshd_draco_options_init(meshd_draco_options *o)
{
    o->quantization_bits = MESHD_DRACO_QP_DEFAULT;
    o->compression_level = MESHD_DRACO_CL_DEFAULT;
    o->vertex_id = true;
}

meshd_status meshd_draco_options_check(const meshd_draco_options *o, meshd_run *run)
{
    if (o->quantization_bits < 0 || o->quantization_bits > MESHD_DRACO_QP_MAX)
        return meshd_fail_param(run, MESHD_E_PARAM, "draco_qp",
                                "parameter draco_qp: %d is out of range 0..%d (0: no quantization, exact "
                                "float32; more bits resolve nothing finer than float32 and cost "
                                "libdraco tables of 2^bits)",
                                o->quantization_bits, MESHD_DRACO_QP_MAX);
    if (o->compression_level < 0 || o->compression_level > MESHD_DRACO_CL_MAX)
        return meshd_fail_param(run, MESHD_E_PARAM, "draco_cl", "parameter draco_cl: %d is out of range 0..%d",
                                o->compression_level, MESHD_DRACO_CL_MAX);
    return MESHD_OK;
}

size_t meshd_draco_layout(const meshd_mesh *m, meshd_draco_attribute *out, size_t cap)
{
    try {
        const std::vector<Slot> slots = layout(m, true);
        for (size_t i = 0; i < slots.size() && i < cap; i++)
            out[i] = {slots[i].name, (uint32_t)i, kind_type(slots[i].kind), slots[i].dims};
        return slots.size();
    } catch (...) {
        return 0;
    }
}

meshd_status meshd_draco_read(const void *data, size_t size, const meshd_read_limits *limits,
                              meshd_mesh **out, meshd_run *run)
{
    try {
        return read_impl(static_cast<const unsigned char *>(data), data ? size : 0, limits, false, out, run);
    } catch (const std::bad_alloc &) {
        return caught(run, "decoding the file", true);
    } catch (...) {
        return caught(run, "decoding the file", false);
    }
}

meshd_status meshd_draco_read_points(const void *data, size_t size, meshd_mesh **out, meshd_run *run)
{
    try {
        return read_impl(static_cast<const unsigned char *>(data), data ? size : 0, NULL, true, out, run);
    } catch (const std::bad_alloc &) {
        return caught(run, "decoding the file", true);
    } catch (...) {
        return caught(run, "decoding the file", false);
    }
}

meshd_status meshd_draco_encode(const meshd_mesh *m, const meshd_draco_options *o,
                                unsigned char **data, size_t *size, meshd_run *run)
{
    meshd_draco_options defaults;
    if (!o) {
        meshd_draco_options_init(&defaults);
        o = &defaults;
    }
    meshd_status st = meshd_draco_options_check(o, run);
    if (st) return st;
    try {
        draco::EncoderBuffer buf;
        if ((st = encode_impl(m, o, &buf, run))) return st;
        return copy_out(buf, data, size, run);
    } catch (const std::bad_alloc &) {
        return caught(run, "encoding the mesh", true);
    } catch (...) {
        return caught(run, "encoding the mesh", false);
    }
}

meshd_status meshd_draco_encode_points(size_t npoints, const uint32_t *corners, size_t nfaces,
                                       meshd_draco_point_attribute *attrs, size_t nattrs,
                                       const meshd_draco_options *o, unsigned char **data, size_t *size,
                                       size_t *decoded_points, size_t *decoded_faces, meshd_run *run)
{
    meshd_status st = meshd_draco_options_check(o, run);
    if (st) return st;
    try {
        draco::EncoderBuffer buf;
        if ((st = encode_points_impl(npoints, corners, nfaces, attrs, nattrs, o, &buf, decoded_points,
                                     decoded_faces, run)))
            return st;
        return copy_out(buf, data, size, run);
    } catch (const std::bad_alloc &) {
        return caught(run, "encoding the primitive", true);
    } catch (...) {
        return caught(run, "encoding the primitive", false);
    }
}

meshd_status meshd_draco_write(FILE *f, const meshd_mesh *m, const meshd_draco_options *o,
                               meshd_run *run)
{
    unsigned char *data = NULL;
    size_t size = 0;
    meshd_status st = meshd_draco_encode(m, o, &data, &size, run);
    if (st) return st;
    if (fwrite(data, 1, size, f) != size) st = meshd_fail(run, MESHD_E_IO, "Draco: writing %zu bytes failed", size);
    meshd_free(data);
    return st;
}

}  // extern "C"
