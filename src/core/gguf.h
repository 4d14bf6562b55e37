// Reading and writing GGUF files (llama.cpp's format, version 3), little-endian:
//
//   "GGUF", u32 version, i64 tensor count, i64 key-value count,
//   key-values: key (u64 length + bytes), i32 value type, value
//               (an array: i32 element type, u64 count, the elements),
//   tensor infos: name (u64 length + bytes, under 64 bytes), u32 dimension count (1-4),
//                 i64 per dimension (ne[0] the fastest), i32 ggml type, u64 offset,
//   padding to general.alignment (u32, a power of 2, default 32), then the data section.
//
// The reader maps the file and checks everything llama.cpp's loader checks before any tensor byte
// is touched: the magic and version, counts that cannot overflow or run past the file, string and
// array lengths, value and tensor types, duplicate keys and tensor names, name lengths, every
// dimension and the element count's overflow, rows whole blocks of their type, and offsets that
// are the running sum of the padded tensor sizes, inside the file. Any fault is one line naming
// the file and the key or tensor.
//
// Quantised types hold blocks of elements along ne[0]: Q8_0 blocks of 32 (an f16 scale and 32
// int8), Q4_K and Q6_K super-blocks of 256 (ggml's k-quants). The ones interp reads are DTypes
// (ggml_dtype), converted whole blocks at a time by core/dtype.h; gguf_dequantize does it by
// ggml type.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "src/core/dtype.h"
#include "src/core/mapped-file.h"

namespace interp::inline core {

enum class GgufValueType : uint32_t { u8 = 0, i8, u16, i16, u32, i32, f32, boolean, string, array, u64, i64, f64 };

// A metadata value: a scalar, a string, or an array of one of them (arrays of arrays are refused).
struct GgufValue {
    GgufValueType type = GgufValueType::u32;
    GgufValueType element = GgufValueType::u32;  // arrays
    int64_t i = 0;      // integer and boolean scalars (u64 above INT64_MAX is refused)
    double f = 0;       // f32 and f64 scalars
    std::string s;      // string scalar
    std::vector<int64_t> ints;          // integer and boolean arrays
    std::vector<double> floats;         // f32 and f64 arrays
    std::vector<std::string> strings;   // string arrays

    bool is_integer() const;
    bool is_float() const { return type == GgufValueType::f32 || type == GgufValueType::f64; }
    size_t count() const;  // elements of an array, 1 for a scalar
};

const char* gguf_value_type_name(GgufValueType t);  // "u32", "array"

// ggml tensor types this reader knows the block layout of.
enum class GgmlType : uint32_t {
    F32 = 0, F16 = 1, Q4_0 = 2, Q4_1 = 3, Q5_0 = 6, Q5_1 = 7, Q8_0 = 8, Q8_1 = 9, Q2_K = 10, Q3_K = 11,
    Q4_K = 12, Q5_K = 13, Q6_K = 14, Q8_K = 15, I8 = 24, I16 = 25, I32 = 26, I64 = 27, F64 = 28, BF16 = 30,
};
std::optional<GgmlType> ggml_type_of(uint32_t id);  // nullopt for an id without a known layout
const char* ggml_type_name(GgmlType t);             // "Q4_K"
int64_t ggml_block_size(GgmlType t);                 // elements per block (1 for plain types)
int64_t ggml_block_bytes(GgmlType t);                // bytes per block
// Bytes of n elements (n a multiple of the block size).
uint64_t ggml_bytes(GgmlType t, int64_t n);
// The DType of the types interp reads (F32, F16, BF16, Q8_0, Q4_K, Q6_K); nullopt for the others.
std::optional<DType> ggml_dtype(GgmlType t);
// Its inverse for a weight dtype (dtype_is_weight).
GgmlType ggml_type(DType t);

struct GgufTensor {
    std::string name;
    GgmlType type = GgmlType::F32;
    std::vector<int64_t> ne;  // ne[0] is the fastest dimension
    uint64_t offset = 0;      // into the data section
    uint64_t nbytes = 0;
    const uint8_t* data = nullptr;

    int64_t numel() const;
};

class GgufFile {
public:
    // Maps and validates `path`; throws Error, one line naming the file and what is wrong.
    explicit GgufFile(const std::string& path);

    const std::string& path() const { return file_.path(); }
    uint32_t version() const { return version_; }
    uint64_t alignment() const { return alignment_; }
    const std::vector<std::pair<std::string, GgufValue>>& metadata() const { return kv_; }
    const GgufValue* find(std::string_view key) const;  // nullptr when absent
    const std::vector<GgufTensor>& tensors() const { return tensors_; }
    const GgufTensor* tensor(std::string_view name) const;  // nullptr when absent

    // Typed lookups that throw Error naming the file and the key when it is missing or of
    // another type; `_or` give the default when it is missing.
    std::string string(std::string_view key) const;
    int64_t integer(std::string_view key) const;
    std::optional<int64_t> integer_or(std::string_view key) const;
    double number(std::string_view key) const;  // an integer or float scalar
    std::optional<double> number_or(std::string_view key) const;

private:
    MappedFile file_;
    uint32_t version_ = 0;
    uint64_t alignment_ = 32;
    std::vector<std::pair<std::string, GgufValue>> kv_;
    std::map<std::string, size_t, std::less<>> key_index_;
    std::vector<GgufTensor> tensors_;
    std::map<std::string, size_t, std::less<>> tensor_index_;
};

// Parses and validates GGUF bytes [bytes, bytes + size); `path` names them in errors. Used by
// GgufFile and the fuzz target.
void gguf_parse(const uint8_t* bytes, size_t size, const std::string& path, uint32_t& version, uint64_t& alignment,
                std::vector<std::pair<std::string, GgufValue>>& kv, std::vector<GgufTensor>& tensors);

// Converts n elements (whole blocks) of type `t` at `src` to f32.
void gguf_dequantize(GgmlType t, const uint8_t* src, float* dst, int64_t n);

// Builds a GGUF file: metadata in the order given, tensors in the order added, each tensor's bytes
// produced when the file is written (one tensor in memory at a time), written atomically.
class GgufWriter {
public:
    void set(const std::string& key, GgufValue value);
    void set_string(const std::string& key, const std::string& v);
    void set_u32(const std::string& key, uint32_t v);
    void set_i32(const std::string& key, int32_t v);
    void set_f32(const std::string& key, float v);
    void set_bool(const std::string& key, bool v);
    // Tensor `name` of `type` and dimensions `ne` (ne[0] fastest); `fill` writes exactly
    // ggml_bytes(type, numel) bytes.
    void add(const std::string& name, GgmlType type, std::vector<int64_t> ne, std::function<void(uint8_t* dst)> fill);
    // With a `progress_label`, the tensors' progress on stderr (core/progress.h) as they are made.
    void write(const std::string& path, const std::string& progress_label = "") const;

private:
    struct Entry {
        std::string name;
        GgmlType type;
        std::vector<int64_t> ne;
        uint64_t nbytes;
        std::function<void(uint8_t*)> fill;
    };
    std::vector<std::pair<std::string, GgufValue>> kv_;
    std::vector<Entry> tensors_;
};

}  // namespace interp::core
