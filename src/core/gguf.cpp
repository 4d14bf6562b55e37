#include "src/core/gguf.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "src/core/atomic-file.h"
#include "src/core/dtype.h"
#include "src/core/error.h"
#include "src/core/progress.h"

namespace interp::inline core {

namespace {

constexpr size_t kMaxName = 64;  // llama.cpp's GGML_MAX_NAME, with the terminating NUL
constexpr int kMaxDims = 4;

struct Layout {
    GgmlType type;
    const char* name;
    int64_t block, bytes;
};

constexpr Layout kLayouts[] = {
    {GgmlType::F32, "F32", 1, 4},       {GgmlType::F16, "F16", 1, 2},       {GgmlType::Q4_0, "Q4_0", 32, 18},
    {GgmlType::Q4_1, "Q4_1", 32, 20},   {GgmlType::Q5_0, "Q5_0", 32, 22},   {GgmlType::Q5_1, "Q5_1", 32, 24},
    {GgmlType::Q8_0, "Q8_0", 32, 34},   {GgmlType::Q8_1, "Q8_1", 32, 36},   {GgmlType::Q2_K, "Q2_K", 256, 84},
    {GgmlType::Q3_K, "Q3_K", 256, 110}, {GgmlType::Q4_K, "Q4_K", 256, 144}, {GgmlType::Q5_K, "Q5_K", 256, 176},
    {GgmlType::Q6_K, "Q6_K", 256, 210}, {GgmlType::Q8_K, "Q8_K", 256, 292}, {GgmlType::I8, "I8", 1, 1},
    {GgmlType::I16, "I16", 1, 2},       {GgmlType::I32, "I32", 1, 4},       {GgmlType::I64, "I64", 1, 8},
    {GgmlType::F64, "F64", 1, 8},       {GgmlType::BF16, "BF16", 1, 2},
};

const Layout& layout(GgmlType t) {
    for (const Layout& l : kLayouts)
        if (l.type == t) return l;
    fail("ggml type ", static_cast<uint32_t>(t), " has no known layout");
}

size_t scalar_size(GgufValueType t) {
    switch (t) {
        case GgufValueType::u8: case GgufValueType::i8: case GgufValueType::boolean: return 1;
        case GgufValueType::u16: case GgufValueType::i16: return 2;
        case GgufValueType::u32: case GgufValueType::i32: case GgufValueType::f32: return 4;
        case GgufValueType::u64: case GgufValueType::i64: case GgufValueType::f64: return 8;
        default: return 0;  // string, array
    }
}

uint64_t pad(uint64_t n, uint64_t align) { return (n + align - 1) / align * align; }

// Reads the GGUF bytes front to back, every read checked against the end.
class Cursor {
public:
    Cursor(const uint8_t* bytes, size_t size, const std::string& path) : p_(bytes), size_(size), path_(path) {}

    size_t at() const { return at_; }
    size_t left() const { return size_ - at_; }
    template <typename T>
    T read(const char* what) {
        if (left() < sizeof(T)) fail(path_, ": truncated at byte ", at_, " (", what, ")");
        T v;
        std::memcpy(&v, p_ + at_, sizeof(T));
        at_ += sizeof(T);
        return v;
    }
    std::string string(const std::string& what) {
        const uint64_t n = read<uint64_t>(what.c_str());
        if (n > left()) fail(path_, ": ", what, ": a string of ", n, " bytes runs past the end of the file");
        std::string s(reinterpret_cast<const char*>(p_ + at_), n);
        at_ += n;
        return s;
    }

private:
    const uint8_t* p_;
    size_t size_, at_ = 0;
    const std::string& path_;
};

bool valid_value_type(uint32_t t) { return t <= static_cast<uint32_t>(GgufValueType::f64); }

int64_t read_integer(Cursor& c, GgufValueType t, const std::string& where, const std::string& path) {
    switch (t) {
        case GgufValueType::u8: return c.read<uint8_t>(where.c_str());
        case GgufValueType::i8: return c.read<int8_t>(where.c_str());
        case GgufValueType::u16: return c.read<uint16_t>(where.c_str());
        case GgufValueType::i16: return c.read<int16_t>(where.c_str());
        case GgufValueType::u32: return c.read<uint32_t>(where.c_str());
        case GgufValueType::i32: return c.read<int32_t>(where.c_str());
        case GgufValueType::i64: return c.read<int64_t>(where.c_str());
        case GgufValueType::boolean: {
            const uint8_t b = c.read<uint8_t>(where.c_str());
            if (b > 1) fail(path, ": ", where, ": a bool of value ", static_cast<int>(b));
            return b;
        }
        case GgufValueType::u64: {
            const uint64_t v = c.read<uint64_t>(where.c_str());
            if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) fail(path, ": ", where, ": u64 ", v, " is out of range");
            return static_cast<int64_t>(v);
        }
        default: fail(path, ": ", where, ": not an integer type");
    }
}

bool integer_type(GgufValueType t) {
    return t != GgufValueType::f32 && t != GgufValueType::f64 && t != GgufValueType::string && t != GgufValueType::array;
}

GgufValue read_value(Cursor& c, GgufValueType type, const std::string& key, const std::string& path) {
    GgufValue v;
    v.type = type;
    if (type == GgufValueType::string) {
        v.s = c.string(key);
    } else if (type == GgufValueType::f32) {
        v.f = c.read<float>(key.c_str());
    } else if (type == GgufValueType::f64) {
        v.f = c.read<double>(key.c_str());
    } else if (type == GgufValueType::array) {
        const uint32_t element = c.read<uint32_t>(key.c_str());
        if (!valid_value_type(element)) fail(path, ": ", key, ": unknown array element type ", element);
        v.element = static_cast<GgufValueType>(element);
        if (v.element == GgufValueType::array) fail(path, ": ", key, ": an array of arrays");
        const uint64_t n = c.read<uint64_t>(key.c_str());
        // Each element takes at least its scalar size (a string its 8-byte length): a count
        // the rest of the file cannot hold is refused before anything is allocated.
        const size_t least = v.element == GgufValueType::string ? 8 : scalar_size(v.element);
        if (n > c.left() / least) fail(path, ": ", key, ": an array of ", n, " elements runs past the end of the file");
        for (uint64_t j = 0; j < n; ++j) {
            const std::string where = key + "[" + std::to_string(j) + "]";
            if (v.element == GgufValueType::string) v.strings.push_back(c.string(where));
            else if (v.element == GgufValueType::f32) v.floats.push_back(c.read<float>(where.c_str()));
            else if (v.element == GgufValueType::f64) v.floats.push_back(c.read<double>(where.c_str()));
            else v.ints.push_back(read_integer(c, v.element, where, path));
        }
    } else {
        v.i = read_integer(c, type, key, path);
    }
    return v;
}

}  // namespace

bool GgufValue::is_integer() const { return integer_type(type); }

size_t GgufValue::count() const {
    if (type != GgufValueType::array) return 1;
    return element == GgufValueType::string ? strings.size() : (element == GgufValueType::f32 || element == GgufValueType::f64) ? floats.size() : ints.size();
}

const char* gguf_value_type_name(GgufValueType t) {
    static const char* names[] = {"u8", "i8", "u16", "i16", "u32", "i32", "f32", "bool", "string", "array", "u64", "i64", "f64"};
    const auto i = static_cast<uint32_t>(t);
    return i < std::size(names) ? names[i] : "unknown";
}

std::optional<GgmlType> ggml_type_of(uint32_t id) {
    for (const Layout& l : kLayouts)
        if (static_cast<uint32_t>(l.type) == id) return l.type;
    return std::nullopt;
}
const char* ggml_type_name(GgmlType t) { return layout(t).name; }
int64_t ggml_block_size(GgmlType t) { return layout(t).block; }
int64_t ggml_block_bytes(GgmlType t) { return layout(t).bytes; }
uint64_t ggml_bytes(GgmlType t, int64_t n) { return static_cast<uint64_t>(n / layout(t).block) * layout(t).bytes; }

int64_t GgufTensor::numel() const {
    int64_t n = 1;
    for (int64_t d : ne) n *= d;
    return n;
}

void gguf_parse(const uint8_t* bytes, size_t size, const std::string& path, uint32_t& version, uint64_t& alignment,
                std::vector<std::pair<std::string, GgufValue>>& kv, std::vector<GgufTensor>& tensors) {
    Cursor c(bytes, size, path);
    if (size < 4 || std::memcmp(bytes, "GGUF", 4) != 0) fail(path, ": not a GGUF file (no GGUF magic)");
    c.read<uint32_t>("magic");
    version = c.read<uint32_t>("version");
    if (version == 1) fail(path, ": GGUF version 1 is not supported (convert it with a newer llama.cpp)");
    if (version < 2 || version > 3) fail(path, ": GGUF version ", version, " is not supported (2 and 3 are)");
    const int64_t n_tensors = c.read<int64_t>("tensor count"), n_kv = c.read<int64_t>("key-value count");
    // A key-value takes at least 13 bytes (key length, type, one byte); a tensor info 32.
    if (n_kv < 0 || static_cast<uint64_t>(n_kv) > c.left() / 13) fail(path, ": key-value count ", n_kv, " does not fit the file");
    if (n_tensors < 0 || static_cast<uint64_t>(n_tensors) > c.left() / 32) fail(path, ": tensor count ", n_tensors, " does not fit the file");

    kv.clear();
    std::map<std::string, size_t, std::less<>> keys;
    for (int64_t k = 0; k < n_kv; ++k) {
        std::string key = c.string("key " + std::to_string(k));
        const uint32_t type = c.read<uint32_t>(key.c_str());
        if (!valid_value_type(type)) fail(path, ": ", key, ": unknown value type ", type);
        if (keys.count(key)) fail(path, ": duplicate key '", key, "'");
        GgufValue v = read_value(c, static_cast<GgufValueType>(type), key, path);
        keys[key] = kv.size();
        kv.emplace_back(std::move(key), std::move(v));
    }
    alignment = 32;
    if (const auto a = keys.find("general.alignment"); a != keys.end()) {
        const GgufValue& v = kv[a->second].second;
        if (v.type != GgufValueType::u32) fail(path, ": general.alignment is a ", gguf_value_type_name(v.type), ", not a u32");
        if (v.i == 0 || (v.i & (v.i - 1)) != 0) fail(path, ": general.alignment ", v.i, " is not a power of 2");
        alignment = static_cast<uint64_t>(v.i);
    }

    tensors.clear();
    std::map<std::string, size_t, std::less<>> names;
    for (int64_t t = 0; t < n_tensors; ++t) {
        GgufTensor info;
        info.name = c.string("tensor " + std::to_string(t) + "'s name");
        if (info.name.size() >= kMaxName)
            fail(path, ": tensor '", info.name, "': a name of ", info.name.size(), " bytes (llama.cpp takes at most ", kMaxName - 1, ")");
        if (names.count(info.name)) fail(path, ": duplicate tensor '", info.name, "'");
        const uint32_t n_dims = c.read<uint32_t>(info.name.c_str());
        if (n_dims < 1 || n_dims > kMaxDims) fail(path, ": tensor '", info.name, "': ", n_dims, " dimensions (1 to ", kMaxDims, ")");
        int64_t numel = 1;
        for (uint32_t j = 0; j < n_dims; ++j) {
            const int64_t d = c.read<int64_t>(info.name.c_str());
            if (d < 0) fail(path, ": tensor '", info.name, "': dimension ", j, " is ", d);
            if (d > 0 && numel > std::numeric_limits<int64_t>::max() / d)
                fail(path, ": tensor '", info.name, "': its element count overflows");
            numel *= d;
            info.ne.push_back(d);
        }
        const uint32_t type = c.read<uint32_t>(info.name.c_str());
        const auto known = ggml_type_of(type);
        if (!known) fail(path, ": tensor '", info.name, "': unknown ggml type ", type);
        info.type = *known;
        if (info.ne[0] % ggml_block_size(info.type) != 0)
            fail(path, ": tensor '", info.name, "': a row of ", info.ne[0], " elements is not whole ", ggml_type_name(info.type), " blocks of ",
                 ggml_block_size(info.type));
        // More blocks than the file has room for cannot be in it (and their byte count could overflow).
        if (static_cast<uint64_t>(numel / ggml_block_size(info.type)) > size / ggml_block_bytes(info.type))
            fail(path, ": tensor '", info.name, "': ", numel, " elements of ", ggml_type_name(info.type), " do not fit the file (", size, " bytes)");
        info.nbytes = ggml_bytes(info.type, numel);
        info.offset = c.read<uint64_t>(info.name.c_str());
        names[info.name] = tensors.size();
        tensors.push_back(std::move(info));
    }
    const uint64_t data_start = pad(c.at(), alignment);
    uint64_t expected = 0;
    for (GgufTensor& t : tensors) {
        if (t.offset != expected)
            fail(path, ": tensor '", t.name, "': offset ", t.offset, ", expected ", expected, " (the padded sizes of the tensors before it)");
        if (t.nbytes > size || expected > size - t.nbytes || data_start > size - t.nbytes - expected)
            fail(path, ": tensor '", t.name, "': its ", t.nbytes, " bytes at offset ", t.offset, " run past the end of the file (",
                 size, " bytes)");
        t.data = bytes + data_start + t.offset;
        expected += pad(t.nbytes, alignment);
    }
}

GgufFile::GgufFile(const std::string& path) : file_(path) {
    gguf_parse(file_.data(), file_.size(), path, version_, alignment_, kv_, tensors_);
    for (size_t i = 0; i < kv_.size(); ++i) key_index_[kv_[i].first] = i;
    for (size_t i = 0; i < tensors_.size(); ++i) tensor_index_[tensors_[i].name] = i;
}

const GgufValue* GgufFile::find(std::string_view key) const {
    const auto it = key_index_.find(key);
    return it == key_index_.end() ? nullptr : &kv_[it->second].second;
}

const GgufTensor* GgufFile::tensor(std::string_view name) const {
    const auto it = tensor_index_.find(name);
    return it == tensor_index_.end() ? nullptr : &tensors_[it->second];
}

std::string GgufFile::string(std::string_view key) const {
    const GgufValue* v = find(key);
    if (!v) fail(path(), ": no key '", key, "'");
    if (v->type != GgufValueType::string) fail(path(), ": ", key, " is a ", gguf_value_type_name(v->type), ", not a string");
    return v->s;
}

std::optional<int64_t> GgufFile::integer_or(std::string_view key) const {
    const GgufValue* v = find(key);
    if (!v) return std::nullopt;
    if (!v->is_integer()) fail(path(), ": ", key, " is a ", gguf_value_type_name(v->type), ", not an integer");
    return v->i;
}

int64_t GgufFile::integer(std::string_view key) const {
    const auto v = integer_or(key);
    if (!v) fail(path(), ": no key '", key, "'");
    return *v;
}

std::optional<double> GgufFile::number_or(std::string_view key) const {
    const GgufValue* v = find(key);
    if (!v) return std::nullopt;
    if (v->is_float()) return v->f;
    if (v->is_integer()) return static_cast<double>(v->i);
    fail(path(), ": ", key, " is a ", gguf_value_type_name(v->type), ", not a number");
}

double GgufFile::number(std::string_view key) const {
    const auto v = number_or(key);
    if (!v) fail(path(), ": no key '", key, "'");
    return *v;
}

// --- blocks: core/dtype.h converts them ------------------------------------------------------

void gguf_dequantize(GgmlType t, const uint8_t* src, float* dst, int64_t n) {
    const auto d = ggml_dtype(t);
    if (!d) fail("ggml type ", ggml_type_name(t), " is not dequantised by interp (F32, F16, BF16, Q8_0, Q4_K, Q6_K are)");
    convert_to_f32(*d, src, dst, static_cast<size_t>(n));
}

std::optional<DType> ggml_dtype(GgmlType t) {
    switch (t) {
        case GgmlType::F32: return DType::F32;
        case GgmlType::F16: return DType::F16;
        case GgmlType::BF16: return DType::BF16;
        case GgmlType::Q8_0: return DType::Q8_0;
        case GgmlType::Q4_K: return DType::Q4_K;
        case GgmlType::Q6_K: return DType::Q6_K;
        default: return std::nullopt;
    }
}

GgmlType ggml_type(DType t) {
    for (const GgmlType g : {GgmlType::F32, GgmlType::F16, GgmlType::BF16, GgmlType::Q8_0, GgmlType::Q4_K, GgmlType::Q6_K})
        if (ggml_dtype(g) == t) return g;
    fail("dtype ", dtype_name(t), " has no ggml type interp writes");
}

// --- writing --------------------------------------------------------------------------------

void GgufWriter::set(const std::string& key, GgufValue value) {
    for (auto& [k, v] : kv_)
        if (k == key) {
            v = std::move(value);
            return;
        }
    kv_.emplace_back(key, std::move(value));
}

void GgufWriter::set_string(const std::string& key, const std::string& s) {
    GgufValue v;
    v.type = GgufValueType::string;
    v.s = s;
    set(key, std::move(v));
}

namespace {
GgufValue integer_value(GgufValueType t, int64_t i) {
    GgufValue v;
    v.type = t;
    v.i = i;
    return v;
}
}  // namespace

void GgufWriter::set_u32(const std::string& key, uint32_t x) { set(key, integer_value(GgufValueType::u32, x)); }
void GgufWriter::set_i32(const std::string& key, int32_t x) { set(key, integer_value(GgufValueType::i32, x)); }
void GgufWriter::set_bool(const std::string& key, bool x) { set(key, integer_value(GgufValueType::boolean, x)); }
void GgufWriter::set_f32(const std::string& key, float x) {
    GgufValue v;
    v.type = GgufValueType::f32;
    v.f = x;
    set(key, std::move(v));
}

void GgufWriter::add(const std::string& name, GgmlType type, std::vector<int64_t> ne, std::function<void(uint8_t*)> fill) {
    if (name.size() >= kMaxName) fail("gguf: tensor name '", name, "' is ", name.size(), " bytes (at most ", kMaxName - 1, ")");
    if (ne.empty() || ne.size() > kMaxDims) fail("gguf: tensor '", name, "' has ", ne.size(), " dimensions");
    if (ne[0] % ggml_block_size(type) != 0) fail("gguf: tensor '", name, "': rows are not whole ", ggml_type_name(type), " blocks");
    int64_t numel = 1;
    for (int64_t d : ne) numel *= d;
    tensors_.push_back({name, type, std::move(ne), ggml_bytes(type, numel), std::move(fill)});
}

namespace {

class Out {
public:
    explicit Out(AtomicFile& f) : f_(f) {}
    template <typename T>
    void put(T v) {
        f_.write(&v, sizeof v);
        at_ += sizeof v;
    }
    void str(const std::string& s) {
        put<uint64_t>(s.size());
        f_.write(s.data(), s.size());
        at_ += s.size();
    }
    void bytes(const void* p, size_t n) {
        f_.write(p, n);
        at_ += n;
    }
    void zeros(uint64_t n) {
        static const char z[64] = {};
        while (n > 0) {
            const size_t k = std::min<uint64_t>(n, sizeof z);
            bytes(z, k);
            n -= k;
        }
    }
    uint64_t at() const { return at_; }

private:
    AtomicFile& f_;
    uint64_t at_ = 0;
};

void put_scalar(Out& o, GgufValueType t, int64_t i, double f) {
    switch (t) {
        case GgufValueType::u8: o.put<uint8_t>(static_cast<uint8_t>(i)); break;
        case GgufValueType::i8: o.put<int8_t>(static_cast<int8_t>(i)); break;
        case GgufValueType::u16: o.put<uint16_t>(static_cast<uint16_t>(i)); break;
        case GgufValueType::i16: o.put<int16_t>(static_cast<int16_t>(i)); break;
        case GgufValueType::u32: o.put<uint32_t>(static_cast<uint32_t>(i)); break;
        case GgufValueType::i32: o.put<int32_t>(static_cast<int32_t>(i)); break;
        case GgufValueType::u64: o.put<uint64_t>(static_cast<uint64_t>(i)); break;
        case GgufValueType::i64: o.put<int64_t>(i); break;
        case GgufValueType::boolean: o.put<uint8_t>(i ? 1 : 0); break;
        case GgufValueType::f32: o.put<float>(static_cast<float>(f)); break;
        case GgufValueType::f64: o.put<double>(f); break;
        default: fail("gguf: not a scalar type");
    }
}

}  // namespace

void GgufWriter::write(const std::string& path, const std::string& progress_label) const {
    uint64_t alignment = 32;
    for (const auto& [k, v] : kv_)
        if (k == "general.alignment") alignment = static_cast<uint64_t>(v.i);
    AtomicFile file(path);
    Out o(file);
    o.bytes("GGUF", 4);
    o.put<uint32_t>(3);
    o.put<int64_t>(static_cast<int64_t>(tensors_.size()));
    o.put<int64_t>(static_cast<int64_t>(kv_.size()));
    for (const auto& [key, v] : kv_) {
        o.str(key);
        o.put<uint32_t>(static_cast<uint32_t>(v.type));
        if (v.type == GgufValueType::string) {
            o.str(v.s);
        } else if (v.type == GgufValueType::array) {
            o.put<uint32_t>(static_cast<uint32_t>(v.element));
            o.put<uint64_t>(v.count());
            if (v.element == GgufValueType::string)
                for (const std::string& s : v.strings) o.str(s);
            else if (v.element == GgufValueType::f32 || v.element == GgufValueType::f64)
                for (double f : v.floats) put_scalar(o, v.element, 0, f);
            else
                for (int64_t i : v.ints) put_scalar(o, v.element, i, 0);
        } else {
            put_scalar(o, v.type, v.i, v.f);
        }
    }
    uint64_t offset = 0;
    for (const Entry& t : tensors_) {
        o.str(t.name);
        o.put<uint32_t>(static_cast<uint32_t>(t.ne.size()));
        for (int64_t d : t.ne) o.put<int64_t>(d);
        o.put<uint32_t>(static_cast<uint32_t>(t.type));
        o.put<uint64_t>(offset);
        offset += pad(t.nbytes, alignment);
    }
    o.zeros(pad(o.at(), alignment) - o.at());
    Progress progress(progress_label, offset, "MiB", 1 << 20, progress_label.empty());
    std::vector<uint8_t> buffer;
    for (const Entry& t : tensors_) {
        buffer.assign(t.nbytes, 0);
        t.fill(buffer.data());
        o.bytes(buffer.data(), buffer.size());
        o.zeros(pad(t.nbytes, alignment) - t.nbytes);
        progress.advance(pad(t.nbytes, alignment));
    }
    file.commit();
    progress.finish();
}

}  // namespace interp::core
