// The onboard calls allocate nothing. Every operator new of this binary is counted, and so is
// every malloc (Eigen allocates with malloc, not with operator new, so counting operator new
// alone would miss it): malloc and friends are interposed and forwarded to glibc's __libc_*.

#include <stride/lmtr/decoder.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>

namespace {
std::atomic<long> g_news{0};
std::atomic<long> g_mallocs{0};
long allocations() { return g_news.load() + g_mallocs.load(); }
}  // namespace

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  *out = __libc_memalign(alignment, n);
  return *out ? 0 : 12;  // ENOMEM
}
void free(void* p) { __libc_free(p); }
}

void* operator new(std::size_t n) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = __libc_memalign(static_cast<std::size_t>(a), n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }

using namespace stride::lmtr;

namespace {

// The paper's sizes: x in R^27, z in R^12, tau in R^312, two hidden layers of 256.
std::shared_ptr<const LmtrModel> paperSizedModel(int lookup_k) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 0.1);
  LmtrModel m;
  m.x_dim = 27;
  m.z_dim = 12;
  m.tau_dim = 312;
  const int sizes[] = {39, 256, 256, 312};
  for (int l = 0; l < 3; ++l) {
    DenseLayer layer;
    layer.activation = l < 2 ? Activation::kElu : Activation::kIdentity;
    layer.weight = RowMatrixXd::NullaryExpr(sizes[l + 1], sizes[l], [&] { return n(rng); });
    layer.bias = Eigen::VectorXd::NullaryExpr(sizes[l + 1], [&] { return n(rng); });
    m.decoder.push_back(layer);
  }
  m.x_mean = Eigen::VectorXd::Zero(27);
  m.x_std = Eigen::VectorXd::Ones(27);
  m.tau_mean = Eigen::VectorXd::Zero(312);
  m.tau_std = Eigen::VectorXd::Ones(312);
  m.lookup_k = lookup_k;
  m.lookup_weights = Eigen::VectorXd::Ones(27);
  m.pairs_x = RowMatrixXd::NullaryExpr(2000, 27, [&] { return n(rng); });
  m.pairs_z = RowMatrixXd::NullaryExpr(2000, 12, [&] { return n(rng); });
  return std::make_shared<const LmtrModel>(std::move(m));
}

}  // namespace

TEST(LmtrAllocation, DecodeAndLookupAllocateNothing) {
  for (int k : {1, 4}) {
    auto model = paperSizedModel(k);
    LmtrDecoder decoder(model);
    LatentLookup lookup(model);
    Eigen::VectorXd x = Eigen::VectorXd::Constant(27, 0.3), z(12), tau(312);
    const long before = allocations();
    for (int i = 0; i < 100; ++i) {
      x[i % 27] += 0.01;
      lookup.lookup(x, z);
      decoder.decode(z, x, tau);
    }
    EXPECT_EQ(allocations() - before, 0) << "k = " << k;
    EXPECT_TRUE(tau.allFinite());
  }
  // The counters are live: an Eigen vector (malloc) and a std::vector (operator new) are seen.
  const long mallocs = g_mallocs.load(), news = g_news.load();
  Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
  std::vector<int> w(100, 1);
  EXPECT_GT(g_mallocs.load() - mallocs, 0);
  EXPECT_GT(g_news.load() - news, 0);
  EXPECT_EQ(v.size() + static_cast<Eigen::Index>(w.size()), 200);
}
