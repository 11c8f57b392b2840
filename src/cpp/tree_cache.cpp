#include "tree_cache.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace hp::layer {

namespace {

constexpr char kMagic[8] = {'H', 'P', 'S', 'T', 'R', 'E', 'E', '1'};
constexpr std::uint64_t kVersion = 1;
constexpr char kTableMagic[8] = {'H', 'P', 'J', 'T', 'A', 'B', 'L', '1'};
constexpr std::uint64_t kTableVersion = 2;

std::mutex& dir_mutex() {
  static std::mutex m;
  return m;
}
std::string& dir_ref() {
  static std::string d;
  return d;
}

std::uint64_t fnv(const unsigned char* p, size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::filesystem::path file_of(const std::string& dir, std::uint64_t hash, double leaf_radius) {
  char name[96];
  std::snprintf(name, sizeof name, "sphere_tree_v%llu_%016llx_%.0fum.bin",
                static_cast<unsigned long long>(kVersion), static_cast<unsigned long long>(hash),
                leaf_radius * 1e6);
  return std::filesystem::path(dir) / name;
}

struct Writer {
  std::string out;
  template <class T>
  void put(const T& v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <class T>
  void put_vec(const std::vector<T>& v) {
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
};

struct Reader {
  const std::string& in;
  size_t pos = 0;
  bool ok = true;
  template <class T>
  T get() {
    T v{};
    if (pos + sizeof(T) > in.size()) {
      ok = false;
      return v;
    }
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  template <class T>
  std::vector<T> get_vec(std::uint64_t n) {
    std::vector<T> v;
    if (n > (in.size() - pos) / sizeof(T)) {
      ok = false;
      return v;
    }
    v.resize(n);
    std::memcpy(v.data(), in.data() + pos, n * sizeof(T));
    pos += n * sizeof(T);
    return v;
  }
};

/// The child ranges, triangle lists and radii of t make a tree over a mesh of n_tris triangles.
bool well_formed(const SphereTree& t, size_t n_tris) {
  const size_t n = t.x.size();
  if (n == 0 || t.y.size() != n || t.z.size() != n || t.r.size() != n || t.first.size() != n ||
      t.count.size() != n || t.tri_off.size() != n + 1 || t.tri_off.front() != 0 ||
      t.tri_off.back() != t.tris.size() || !(t.leaf_radius > 0))
    return false;
  for (size_t k = 0; k < n; ++k) {
    if (!std::isfinite(t.x[k]) || !std::isfinite(t.y[k]) || !std::isfinite(t.z[k]) ||
        !(t.r[k] >= 0) || !std::isfinite(t.r[k]) || t.tri_off[k] > t.tri_off[k + 1])
      return false;
    if (t.count[k] > 8 || (t.count[k] > 0 && (t.first[k] < 1 || t.first[k] + t.count[k] > n)))
      return false;
  }
  for (std::uint32_t tri : t.tris)
    if (tri >= n_tris) return false;
  return true;
}

void write_atomically(const std::string& dir, const std::filesystem::path& path,
                      const std::string& out);

/// The whole content of the file at `path` when it starts with `magic` (8 bytes) and ends with
/// the checksum of everything before it; "" otherwise (absent, truncated or corrupt).
std::string read_checked(const std::filesystem::path& path, const char* magic) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  std::string in((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (in.size() < 8 + 2 * sizeof(std::uint64_t)) return {};
  const size_t body = in.size() - sizeof(std::uint64_t);
  std::uint64_t sum;
  std::memcpy(&sum, in.data() + body, sizeof sum);
  if (std::memcmp(in.data(), magic, 8) != 0 ||
      fnv(reinterpret_cast<const unsigned char*>(in.data()), body) != sum)
    return {};
  return in;
}

}  // namespace

void set_tree_cache_dir(const std::string& dir) {
  std::lock_guard<std::mutex> lock(dir_mutex());
  dir_ref() = dir;
}

std::string tree_cache_dir() {
  std::lock_guard<std::mutex> lock(dir_mutex());
  return dir_ref();
}

std::shared_ptr<const SphereTree> load_tree(std::uint64_t hash, const std::vector<double>& V,
                                            const std::vector<int>& T, double leaf_radius) {
  const std::string dir = tree_cache_dir();
  if (dir.empty()) return nullptr;
  const std::string in = read_checked(file_of(dir, hash, leaf_radius), kMagic);
  if (in.empty()) return nullptr;
  const size_t body = in.size() - sizeof(std::uint64_t);
  Reader r{in, sizeof kMagic};
  const auto version = r.get<std::uint64_t>();
  const auto built_to = r.get<double>();
  const auto nV = r.get<std::uint64_t>(), nT = r.get<std::uint64_t>();
  const auto n = r.get<std::uint64_t>(), n_tris = r.get<std::uint64_t>();
  if (!r.ok || version != kVersion || built_to != leaf_radius || nV != V.size() || nT != T.size())
    return nullptr;
  auto t = std::make_shared<SphereTree>();
  t->leaf_radius = r.get<double>();
  t->V = r.get_vec<double>(nV);
  t->T = r.get_vec<int>(nT);
  if (!r.ok || t->V != V || t->T != T) return nullptr;  // another mesh with the same hash
  t->x = r.get_vec<double>(n);
  t->y = r.get_vec<double>(n);
  t->z = r.get_vec<double>(n);
  t->r = r.get_vec<double>(n);
  t->first = r.get_vec<std::uint32_t>(n);
  t->count = r.get_vec<std::uint8_t>(n);
  t->tri_off = r.get_vec<std::uint32_t>(n + 1);
  t->tris = r.get_vec<std::uint32_t>(n_tris);
  if (!r.ok || r.pos != body || !well_formed(*t, T.size() / 3)) return nullptr;
  return t;
}

void save_tree(std::uint64_t hash, const SphereTree& t, double leaf_radius) {
  const std::string dir = tree_cache_dir();
  if (dir.empty() || t.size() == 0) return;
  Writer w;
  w.out.append(kMagic, sizeof kMagic);
  w.put(kVersion);
  w.put(leaf_radius);
  w.put(static_cast<std::uint64_t>(t.V.size()));
  w.put(static_cast<std::uint64_t>(t.T.size()));
  w.put(static_cast<std::uint64_t>(t.size()));
  w.put(static_cast<std::uint64_t>(t.tris.size()));
  w.put(t.leaf_radius);
  w.put_vec(t.V);
  w.put_vec(t.T);
  w.put_vec(t.x);
  w.put_vec(t.y);
  w.put_vec(t.z);
  w.put_vec(t.r);
  w.put_vec(t.first);
  w.put_vec(t.count);
  w.put_vec(t.tri_off);
  w.put_vec(t.tris);
  w.put(fnv(reinterpret_cast<const unsigned char*>(w.out.data()), w.out.size()));
  write_atomically(dir, file_of(dir, hash, leaf_radius), w.out);
}

namespace {

/// Write `out` to `path` (in folder `dir`, created if need be) through a temporary file and a
/// rename, so that readers never see half a file; errors ignored.
void write_atomically(const std::string& dir, const std::filesystem::path& path,
                      const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  std::ostringstream tmp_name;
  static std::atomic<unsigned> serial{0};
  tmp_name << path.string() << ".tmp" << ::getpid() << "_" << std::this_thread::get_id() << "_"
           << serial++;
  {
    std::ofstream f(tmp_name.str(), std::ios::binary | std::ios::trunc);
    if (!f) return;
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
    if (!f) {
      f.close();
      std::filesystem::remove(tmp_name.str(), ec);
      return;
    }
  }
  std::filesystem::rename(tmp_name.str(), path, ec);
  if (ec) std::filesystem::remove(tmp_name.str(), ec);
}

std::filesystem::path table_file_of(const std::string& dir, const std::string& key) {
  char name[64];
  std::snprintf(name, sizeof name, "joint_table_v%llu_%016llx.bin",
                static_cast<unsigned long long>(kTableVersion),
                static_cast<unsigned long long>(
                    fnv(reinterpret_cast<const unsigned char*>(key.data()), key.size())));
  return std::filesystem::path(dir) / name;
}

}  // namespace

std::shared_ptr<const JointTable> load_table(const std::string& key) {
  const std::string dir = tree_cache_dir();
  if (dir.empty()) return nullptr;
  const std::string in = read_checked(table_file_of(dir, key), kTableMagic);
  if (in.empty()) return nullptr;
  const size_t body = in.size() - sizeof(std::uint64_t);
  Reader r{in, sizeof kTableMagic};
  const auto version = r.get<std::uint64_t>();
  const auto n_key = r.get<std::uint64_t>();
  if (!r.ok || version != kTableVersion || n_key != key.size()) return nullptr;
  const auto k = r.get_vec<char>(n_key);
  if (!r.ok || std::string(k.begin(), k.end()) != key) return nullptr;  // another table
  auto t = std::make_shared<JointTable>();
  t->dims = r.get<int>();
  for (int d = 0; d < 2; ++d) {
    t->iq[d] = r.get<int>();
    t->joint[d] = r.get<int>();
    t->lo[d] = r.get<double>();
    t->span[d] = r.get<double>();
    t->w[d] = r.get<double>();
    t->n[d] = r.get<std::int64_t>();
    t->periodic[d] = r.get<std::uint8_t>() != 0;
  }
  t->n_set = r.get<std::uint64_t>();
  const auto n_words = r.get<std::uint64_t>();
  if (!r.ok || t->dims < 1 || t->dims > 2) return nullptr;
  std::size_t cells = 1;
  for (int d = 0; d < 2; ++d) {
    if (t->n[d] < 1 || t->n[d] > (std::int64_t{1} << 30) || !(t->w[d] > 0) ||
        !std::isfinite(t->w[d]) || !std::isfinite(t->lo[d]) || !(t->span[d] >= 0) ||
        (d < t->dims && (t->iq[d] < 0 || t->joint[d] < 0)))
      return nullptr;
    cells *= static_cast<std::size_t>(t->n[d]);
  }
  if (n_words != (cells + 63) / 64) return nullptr;
  t->bits = r.get_vec<std::uint64_t>(n_words);
  if (!r.ok || r.pos != body) return nullptr;
  std::size_t set = 0;
  for (const auto b : t->bits) set += static_cast<std::size_t>(__builtin_popcountll(b));
  if (set != t->n_set) return nullptr;
  return t;
}

void save_table(const std::string& key, const JointTable& t) {
  const std::string dir = tree_cache_dir();
  if (dir.empty()) return;
  Writer w;
  w.out.append(kTableMagic, sizeof kTableMagic);
  w.put(kTableVersion);
  w.put(static_cast<std::uint64_t>(key.size()));
  w.out.append(key);
  w.put(t.dims);
  for (int d = 0; d < 2; ++d) {
    w.put(t.iq[d]);
    w.put(t.joint[d]);
    w.put(t.lo[d]);
    w.put(t.span[d]);
    w.put(t.w[d]);
    w.put(t.n[d]);
    w.put(static_cast<std::uint8_t>(t.periodic[d]));
  }
  w.put(static_cast<std::uint64_t>(t.n_set));
  w.put(static_cast<std::uint64_t>(t.bits.size()));
  w.put_vec(t.bits);
  w.put(fnv(reinterpret_cast<const unsigned char*>(w.out.data()), w.out.size()));
  write_atomically(dir, table_file_of(dir, key), w.out);
}

}  // namespace hp::layer
