// libFuzzer harness of the Zarr metadata parsers and chunk decoders. Input: array metadata
// (v2 .zarray, or v3 zarr.json when it mentions "zarr_format":3 / node_type), a NUL byte, then
// the bytes every chunk key (or shard) holds, served by an in-memory store. The harness opens the
// array and gathers a bounded box through the chunk cache. Accepted metadata must read or fail
// with an unfurl::Error; no decoded chunk may exceed its declared size (checked by the decoders).

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "unfurl/core/error.hpp"
#include "zarr_array.hpp"

namespace {

using namespace unfurl::volume::zarr;

class OneValueStore final : public Store {
public:
  explicit OneValueStore(Bytes value) : m_value(std::move(value)) {}
  std::vector<std::optional<Bytes>> read(std::span<const Request> requests) override {
    std::vector<std::optional<Bytes>> out;
    for (const Request& r : requests) {
      checkKey(r.key);
      if (r.kind == Request::Kind::Whole) {
        out.push_back(m_value);
        continue;
      }
      const std::uint64_t size = m_value.size();
      const std::uint64_t offset = r.kind == Request::Kind::Suffix ? size - std::min(size, r.length) : r.offset;
      if (offset > size || r.length > size - offset)
        throw unfurl::InvalidInputError(describe(r.key) + ": range past the end");
      out.push_back(
          Bytes(m_value.begin() + std::ptrdiff_t(offset), m_value.begin() + std::ptrdiff_t(offset + r.length)));
    }
    return out;
  }
  std::string describe(const std::string& key) const override { return "fuzz:" + key; }
  StoreStats stats() const override { return {}; }

private:
  Bytes m_value;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = input.find('\0');
  const std::string meta(input.substr(0, nul));
  Bytes chunk;
  if (nul != std::string_view::npos) chunk.assign(data + nul + 1, data + size);
  try {
    const bool v3 = meta.find("node_type") != std::string::npos;
    ArrayMeta m = v3 ? parseZarrJsonV3(meta, "fuzz:zarr.json") : parseZarrayV2(meta, "fuzz:.zarray");
    const std::size_t rank = m.shape.size();
    if (rank < 3) return 0;
    ChunkCacheOptions o;
    o.cacheBytes = std::size_t(64) << 20;
    ZarrArray array(std::make_shared<OneValueStore>(std::move(chunk)), "", m,
                    {int(rank) - 1, int(rank) - 2, int(rank) - 3}, o);
    int n[3];
    for (int k = 0; k < 3; ++k) n[k] = int(std::min<std::int64_t>(array.dims()[k], 20));
    std::vector<float> out(std::size_t(n[0]) * n[1] * n[2]);
    ChunkRefs refs;
    array.gather(0, 0, 0, n[0], n[1], n[2], out.data(), 0.0f, refs);
  } catch (const unfurl::Error&) {
  }
  return 0;
}
