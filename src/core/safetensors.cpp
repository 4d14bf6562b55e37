#include "src/core/safetensors.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>

#include <nlohmann/json.hpp>

#include "src/core/atomic-file.h"
#include "src/core/error.h"

namespace interp::inline core {

namespace {

// The reference implementation refuses headers above 100 MB; so do we, before parsing them.
constexpr uint64_t kMaxHeaderBytes = 100'000'000;

std::string offsets_string(uint64_t begin, uint64_t end) { return cat("[", begin, ",", end, ")"); }

// Reads a JSON number that must be a non-negative integer.
bool as_unsigned(const nlohmann::json& v, uint64_t& out) {
    if (v.is_number_unsigned()) {
        out = v.get<uint64_t>();
        return true;
    }
    if (v.is_number_integer() && v.get<int64_t>() >= 0) {
        out = static_cast<uint64_t>(v.get<int64_t>());
        return true;
    }
    return false;
}

TensorInfo parse_tensor(const std::string& path, const std::string& name, const nlohmann::json& entry) {
    auto where = [&] { return cat(path, ": tensor '", name, "': "); };
    if (!entry.is_object()) fail(where(), "entry is not a JSON object");
    TensorInfo t;
    t.name = name;

    auto dtype_it = entry.find("dtype");
    if (dtype_it == entry.end()) fail(where(), "missing 'dtype'");
    if (!dtype_it->is_string()) fail(where(), "'dtype' is not a string");
    auto dtype = dtype_from_name(dtype_it->get<std::string>());
    if (!dtype) fail(where(), "unknown dtype '", dtype_it->get<std::string>(), "'");
    t.dtype = *dtype;

    auto shape_it = entry.find("shape");
    if (shape_it == entry.end()) fail(where(), "missing 'shape'");
    if (!shape_it->is_array()) fail(where(), "'shape' is not an array");
    for (const auto& dim : *shape_it) {
        uint64_t d = 0;
        if (!as_unsigned(dim, d) || d > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
            fail(where(), "'shape' must hold non-negative integers");
        t.shape.push_back(static_cast<int64_t>(d));
    }

    auto off_it = entry.find("data_offsets");
    if (off_it == entry.end()) fail(where(), "missing 'data_offsets'");
    if (!off_it->is_array() || off_it->size() != 2 || !as_unsigned((*off_it)[0], t.begin) ||
        !as_unsigned((*off_it)[1], t.end))
        fail(where(), "'data_offsets' must be two non-negative integers");
    if (t.end < t.begin) fail(where(), "data_offsets ", offsets_string(t.begin, t.end), " out of order (end before begin)");

    // numel * element size, refusing anything that overflows 64 bits.
    uint64_t bytes = dtype_size(t.dtype);
    for (int64_t d : t.shape)
        if (__builtin_mul_overflow(bytes, static_cast<uint64_t>(d), &bytes))
            fail(where(), "shape ", shape_string(t.shape), " is too large");
    if (bytes != t.end - t.begin)
        fail(where(), "shape ", shape_string(t.shape), " of ", dtype_name(t.dtype), " is ", bytes,
             " bytes but data_offsets ", offsets_string(t.begin, t.end), " span ", t.end - t.begin);
    return t;
}

}  // namespace

uint64_t TensorInfo::numel() const {
    uint64_t n = 1;
    for (int64_t d : shape) n *= static_cast<uint64_t>(d);  // validated not to overflow at parse time
    return n;
}

std::string shape_string(const std::vector<int64_t>& shape) {
    std::string s = "[";
    for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
    return s + "]";
}

SafetensorsHeader safetensors_parse(const uint8_t* bytes, size_t size, const std::string& path) {
    if (size < 8) fail(path, ": truncated: ", size, " bytes, too short for a safetensors header (needs 8 or more)");
    uint64_t header_len = 0;
    for (int i = 7; i >= 0; --i) header_len = (header_len << 8) | bytes[i];  // little-endian
    if (header_len > size - 8)
        fail(path, ": header length ", header_len, " runs past the end of the file (size ", size, ")");
    if (header_len > kMaxHeaderBytes) fail(path, ": header length ", header_len, " exceeds the 100 MB limit");

    const char* text = reinterpret_cast<const char*>(bytes + 8);
    nlohmann::json header;
    try {
        header = nlohmann::json::parse(text, text + header_len);
    } catch (const nlohmann::json::exception& e) {
        std::string what = e.what();
        auto pos = what.find("] ");  // drop the "[json.exception.parse_error.101] " tag
        fail(path, ": header is not valid JSON: ", pos == std::string::npos ? what : what.substr(pos + 2));
    }
    if (!header.is_object()) fail(path, ": header is not a JSON object");

    SafetensorsHeader out;
    out.data_start = 8 + header_len;
    const uint64_t data_size = size - out.data_start;
    for (const auto& [key, value] : header.items()) {
        if (key == "__metadata__") {
            if (!value.is_object()) fail(path, ": '__metadata__' is not a JSON object");
            for (const auto& [mk, mv] : value.items()) {
                if (!mv.is_string()) fail(path, ": '__metadata__' entry '", mk, "' is not a string");
                out.metadata[mk] = mv.get<std::string>();
            }
            continue;
        }
        TensorInfo t = parse_tensor(path, key, value);
        if (t.end > data_size)
            fail(path, ": tensor '", key, "': data_offsets ", offsets_string(t.begin, t.end),
                 " past end of file (size ", size, ", data section ", data_size, " bytes)");
        out.tensors.push_back(std::move(t));
    }

    std::sort(out.tensors.begin(), out.tensors.end(), [](const TensorInfo& a, const TensorInfo& b) {
        return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
    });
    // Sorted by begin, a tensor overlaps another iff it starts before the furthest end seen so far.
    // Empty tensors occupy no bytes and overlap nothing.
    const TensorInfo* furthest = nullptr;
    for (const auto& t : out.tensors) {
        if (t.begin == t.end) continue;
        if (furthest && t.begin < furthest->end)
            fail(path, ": tensor '", t.name, "': data_offsets ", offsets_string(t.begin, t.end),
                 " overlap tensor '", furthest->name, "' ", offsets_string(furthest->begin, furthest->end));
        if (!furthest || t.end > furthest->end) furthest = &t;
    }
    return out;
}

SafetensorsFile::SafetensorsFile(const std::string& path) : file_(path) {
    header_ = safetensors_parse(file_.data(), file_.size(), path);
    for (size_t i = 0; i < header_.tensors.size(); ++i) by_name_[header_.tensors[i].name] = i;
}

const TensorInfo* SafetensorsFile::find(std::string_view name) const {
    auto it = by_name_.find(std::string(name));
    return it == by_name_.end() ? nullptr : &header_.tensors[it->second];
}

SafetensorsWriter::Entry& SafetensorsWriter::append(const std::string& name, DType dtype, std::vector<int64_t> shape) {
    Entry e;
    e.info.name = name;
    e.info.dtype = dtype;
    e.info.shape = std::move(shape);
    e.info.begin = data_size_;
    e.info.end = data_size_ + e.info.numel() * dtype_size(dtype);
    data_size_ = e.info.end;
    entries_.push_back(std::move(e));
    return entries_.back();
}

void SafetensorsWriter::add(const std::string& name, DType dtype, std::vector<int64_t> shape, Fill fill) {
    append(name, dtype, std::move(shape)).fill = std::move(fill);
}

void SafetensorsWriter::add_stream(const std::string& name, DType dtype, std::vector<int64_t> shape, Stream stream) {
    append(name, dtype, std::move(shape)).stream = std::move(stream);
}

void SafetensorsWriter::write(const std::string& path) const {
    nlohmann::ordered_json header = nlohmann::ordered_json::object();
    if (!metadata_.empty()) header["__metadata__"] = metadata_;
    for (const auto& e : entries_) {
        header[e.info.name] = {{"dtype", dtype_name(e.info.dtype)},
                               {"shape", e.info.shape},
                               {"data_offsets", {e.info.begin, e.info.end}}};
    }
    std::string text = header.dump();
    text.append((8 - text.size() % 8) % 8, ' ');  // keep the data section 8-byte aligned

    AtomicFile out(path);
    uint8_t len[8];
    for (int i = 0; i < 8; ++i) len[i] = static_cast<uint8_t>(static_cast<uint64_t>(text.size()) >> (8 * i));
    out.write(len, 8);
    out.write(text.data(), text.size());
    // One buffer for all tensors, sized for the largest and never cleared: each fill writes all of
    // its bytes, and reusing the pages avoids faulting in fresh memory per tensor.
    uint64_t largest = 0;
    for (const auto& e : entries_)
        if (e.fill) largest = std::max(largest, e.info.nbytes());
    std::unique_ptr<uint8_t[]> buffer(new uint8_t[largest ? largest : 1]);
    for (const auto& e : entries_) {
        if (e.fill) {
            e.fill(buffer.get());
            out.write(buffer.get(), e.info.nbytes());
            continue;
        }
        uint64_t written = 0;
        e.stream([&](const void* data, size_t n) {
            out.write(data, n);
            written += n;
        });
        if (written != e.info.nbytes())
            fail(path, ": tensor '", e.info.name, "': ", written, " bytes written, ", e.info.nbytes(), " expected");
    }
    out.commit();
}

}  // namespace interp::core
