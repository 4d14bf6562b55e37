// Reading and writing Hugging Face safetensors files: an 8-byte little-endian header length N,
// N bytes of JSON ({"name": {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {...}}),
// then the data section, offsets relative to its start. The reader maps the file and validates
// every offset before anything touches tensor bytes, so no input can make it read out of bounds.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "src/core/dtype.h"
#include "src/core/mapped-file.h"

namespace interp::inline core {

struct TensorInfo {
    std::string name;
    DType dtype = DType::F32;
    std::vector<int64_t> shape;
    uint64_t begin = 0;  // byte offsets into the data section, [begin, end)
    uint64_t end = 0;

    uint64_t numel() const;
    uint64_t nbytes() const { return end - begin; }
};

struct SafetensorsHeader {
    std::vector<TensorInfo> tensors;  // sorted by begin offset
    std::map<std::string, std::string> metadata;
    uint64_t data_start = 0;  // 8 + header length
};

// Parses and validates the header of a safetensors file whose bytes are [bytes, bytes + size).
// `path` only names the file in error messages. Throws Error on any malformed input.
SafetensorsHeader safetensors_parse(const uint8_t* bytes, size_t size, const std::string& path);

// "[4096, 11008]"
std::string shape_string(const std::vector<int64_t>& shape);

// A mapped, validated safetensors file. Tensor bytes are views into the mapping.
class SafetensorsFile {
public:
    explicit SafetensorsFile(const std::string& path);

    const std::string& path() const { return file_.path(); }
    size_t file_size() const { return file_.size(); }
    const std::vector<TensorInfo>& tensors() const { return header_.tensors; }
    const std::map<std::string, std::string>& metadata() const { return header_.metadata; }
    const TensorInfo* find(std::string_view name) const;  // nullptr when absent
    const uint8_t* data(const TensorInfo& t) const { return file_.data() + header_.data_start + t.begin; }

private:
    MappedFile file_;
    SafetensorsHeader header_;
    std::unordered_map<std::string, size_t> by_name_;
};

// Builds a safetensors file tensor by tensor. Tensor bytes are produced when the file is written,
// one tensor at a time, so a writer of a multi-GiB checkpoint holds one tensor in memory at most.
class SafetensorsWriter {
public:
    using Fill = std::function<void(uint8_t* dst)>;  // must write all numel * dtype_size bytes

    // Writes a tensor's bytes in pieces, in order, through `write`; for tensors too large to hold.
    using Write = std::function<void(const void* data, size_t n)>;
    using Stream = std::function<void(const Write& write)>;

    void set_metadata(const std::string& key, const std::string& value) { metadata_[key] = value; }
    void add(const std::string& name, DType dtype, std::vector<int64_t> shape, Fill fill);
    void add_stream(const std::string& name, DType dtype, std::vector<int64_t> shape, Stream stream);
    uint64_t data_size() const { return data_size_; }
    // Writes the file atomically: a temporary beside `path`, renamed over it when complete.
    void write(const std::string& path) const;

private:
    struct Entry {
        TensorInfo info;
        Fill fill;      // one of fill and stream is set
        Stream stream;
    };
    Entry& append(const std::string& name, DType dtype, std::vector<int64_t> shape);
    std::map<std::string, std::string> metadata_;
    std::vector<Entry> entries_;
    uint64_t data_size_ = 0;
};

}  // namespace interp::core
