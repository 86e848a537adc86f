// A sparse LDL^T for Ipopt's augmented (KKT) systems, behind the MA27 calling convention so that
// Ipopt 3.11's HSL loader can use it (linear_solver = ma27 after LSL_loadHSL on this library; see
// kkt_ldl.hpp). It is not HSL's MA27: no numerical pivoting, a fixed elimination order.
//
// Why it is stable enough without pivoting: the KKT matrix is [H A'; A -C] with H > 0 on the
// primal rows (diagonal > 0) and C >= 0 on the multiplier rows (diagonal <= 0). Eliminating a
// primal row keeps the remaining primal block positive definite, eliminating a multiplier row with
// a negative pivot keeps C positive semi-definite, so every pivot has its row's sign; the only
// failure is a multiplier pivot of zero, which happens when a multiplier row is eliminated before
// any primal row it touches. Every multiplier row is therefore paired with a primal neighbour
// (largest a^2 / h), the pairs are ordered as single nodes (AMD on the compressed graph) and the
// primal row of a pair is eliminated first, so the multiplier's pivot is about -a^2 / h, with
// multipliers bounded by ratios of Jacobian entries rather than by 1 / delta_c.
// The signs of D give the inertia Ipopt asks for. An indefinite H (exact Hessian) shows as a
// primal row with a negative pivot, i.e. wrong inertia, which Ipopt corrects by increasing delta_w.
//
// State between calls lives only in the arrays Ipopt owns (the MA27 contract):
//   IKEEP (3n): [0, n) elimination order, [n] kOrderFromValues when that order was made from values,
//     [n + 1] the token of the symbolic cache in IW.
//   IW: the symbolic cache (see writeCache), then L's column pointers (n + 1), its row indices,
//     the order (n).
//   A:  [0, n) D, [n, 2n) the symmetric scaling, then the values of L.

#include <stride/planner/kkt_ldl.hpp>

#include <amd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace {

using Int = int;
constexpr Int kOrderFromValues = 0x51d1;

// Full symmetric pattern (both triangles, diagonal once) of the triplets, duplicates kept (their
// values add up in the factorization). pos[2k], pos[2k+1]: where triplet k's value goes (-1: none).
struct Pattern {
  Int n = 0;
  std::vector<Int> colptr, rowind, pos;
};

Pattern buildPattern(Int n, Int nz, const Int* irn, const Int* jcn) {
  Pattern P;
  P.n = n;
  P.colptr.assign(static_cast<size_t>(n) + 1, 0);
  P.pos.assign(2 * static_cast<size_t>(nz), -1);
  for (Int k = 0; k < nz; ++k) {
    const Int r = irn[k] - 1, c = jcn[k] - 1;
    if (r < 0 || r >= n || c < 0 || c >= n) continue;  // MA27 ignores out-of-range entries
    ++P.colptr[static_cast<size_t>(c) + 1];
    if (r != c) ++P.colptr[static_cast<size_t>(r) + 1];
  }
  for (Int j = 0; j < n; ++j) P.colptr[j + 1] += P.colptr[j];
  P.rowind.resize(static_cast<size_t>(P.colptr[n]));
  std::vector<Int> next(P.colptr.begin(), P.colptr.end() - 1);
  for (Int k = 0; k < nz; ++k) {
    const Int r = irn[k] - 1, c = jcn[k] - 1;
    if (r < 0 || r >= n || c < 0 || c >= n) continue;
    Int q = next[c]++;
    P.rowind[q] = r;
    P.pos[2 * k] = q;
    if (r != c) {
      q = next[r]++;
      P.rowind[q] = c;
      P.pos[2 * k + 1] = q;
    }
  }
  return P;
}

std::vector<double> scatterValues(const Pattern& P, Int nz, const double* a) {
  std::vector<double> v(P.rowind.size(), 0.0);
  for (Int k = 0; k < nz; ++k)
    for (int s = 0; s < 2; ++s)
      if (P.pos[2 * k + s] >= 0) v[P.pos[2 * k + s]] += a[k];
  return v;
}

// Symmetric equilibration (Ruiz, max norm): s such that every row of diag(s) A diag(s) has its
// largest entry near 1. The barrier terms span many orders of magnitude near convergence;
// scaling keeps the pivot test and the pairing weights meaningful. Applies it to v.
std::vector<double> equilibrate(const Pattern& P, std::vector<double>* v) {
  const Int n = P.n;
  std::vector<double> s(static_cast<size_t>(n), 1.0), c(static_cast<size_t>(n));
  for (int pass = 0; pass < 4; ++pass) {
    for (Int j = 0; j < n; ++j) {
      double m = 0.0;
      for (Int q = P.colptr[j]; q < P.colptr[j + 1]; ++q) m = std::max(m, std::abs((*v)[q]));
      c[j] = m > 0.0 && std::isfinite(m) ? 1.0 / std::sqrt(m) : 1.0;
      s[j] *= c[j];
    }
    for (Int j = 0; j < n; ++j)
      for (Int q = P.colptr[j]; q < P.colptr[j + 1]; ++q) (*v)[q] *= c[j] * c[P.rowind[q]];
  }
  return s;
}

// AMD on the graph of `groups` (group[i] = node of row i), expanded so that the members of a
// group follow each other in the order given by `members`.
std::vector<Int> orderGroups(const Pattern& P, const std::vector<Int>& group, Int num_groups,
                             const std::vector<std::vector<Int>>& members) {
  const Int n = P.n;
  std::vector<Int> gp(static_cast<size_t>(num_groups) + 1, 0), gi;
  std::vector<Int> mark(static_cast<size_t>(num_groups), -1);
  gi.reserve(P.rowind.size());
  for (Int g = 0; g < num_groups; ++g) {
    for (Int i : members[g])
      for (Int q = P.colptr[i]; q < P.colptr[i + 1]; ++q) {
        const Int h = group[P.rowind[q]];
        if (h == g || mark[h] == g) continue;
        mark[h] = g;
        gi.push_back(h);
      }
    gp[g + 1] = static_cast<Int>(gi.size());
  }
  std::vector<Int> gperm(static_cast<size_t>(num_groups));
  double control[AMD_CONTROL], info[AMD_INFO];
  amd_defaults(control);
  if (num_groups > 0 && amd_order(num_groups, gp.data(), gi.empty() ? nullptr : gi.data(), gperm.data(), control, info) < 0)
    for (Int g = 0; g < num_groups; ++g) gperm[g] = g;  // AMD failed (out of memory): natural order
  std::vector<Int> perm;
  perm.reserve(static_cast<size_t>(n));
  for (Int g : gperm)
    for (Int i : members[g]) perm.push_back(i);
  return perm;
}

// Plain AMD on the pattern (no values yet): only to size the factor before the first values come.
std::vector<Int> structuralOrder(const Pattern& P) {
  std::vector<Int> group(static_cast<size_t>(P.n));
  std::vector<std::vector<Int>> members(static_cast<size_t>(P.n));
  for (Int i = 0; i < P.n; ++i) {
    group[i] = i;
    members[i] = {i};
  }
  return orderGroups(P, group, P.n, members);
}

// The order described at the top of the file, from the current values.
std::vector<Int> valueOrder(const Pattern& P, const std::vector<double>& v) {
  const Int n = P.n;
  std::vector<double> diag(static_cast<size_t>(n), 0.0);
  for (Int j = 0; j < n; ++j)
    for (Int q = P.colptr[j]; q < P.colptr[j + 1]; ++q)
      if (P.rowind[q] == j) diag[j] += v[q];
  std::vector<char> multiplier(static_cast<size_t>(n));
  for (Int i = 0; i < n; ++i) multiplier[i] = !(diag[i] > 0.0);
  // Greedy matching of multiplier rows to primal rows, most constrained rows first, then one
  // augmenting-path pass for rows the greedy pass left alone.
  std::vector<Int> partner(static_cast<size_t>(n), -1);  // multiplier -> primal and primal -> multiplier
  std::vector<Int> rows;
  std::vector<Int> degree(static_cast<size_t>(n), 0);
  for (Int i = 0; i < n; ++i) {
    if (!multiplier[i]) continue;
    rows.push_back(i);
    for (Int q = P.colptr[i]; q < P.colptr[i + 1]; ++q)
      if (!multiplier[P.rowind[q]] && v[q] != 0.0) ++degree[i];
  }
  std::stable_sort(rows.begin(), rows.end(), [&](Int a, Int b) { return degree[a] < degree[b]; });
  for (Int r : rows) {
    Int best = -1;
    double best_w = 0.0;
    for (Int q = P.colptr[r]; q < P.colptr[r + 1]; ++q) {
      const Int j = P.rowind[q];
      if (multiplier[j] || partner[j] >= 0 || v[q] == 0.0) continue;
      const double w = v[q] * v[q] / diag[j];
      if (w > best_w) {
        best_w = w;
        best = j;
      }
    }
    if (best >= 0) {
      partner[r] = best;
      partner[best] = r;
    }
  }
  std::vector<Int> visited(static_cast<size_t>(n), -1);
  std::vector<std::pair<Int, Int>> stack;  // (multiplier row, next entry to try)
  std::vector<Int> path_primal;
  for (Int r0 : rows) {
    if (partner[r0] >= 0) continue;
    // Depth-first search for an alternating path ending at a free primal row.
    stack.assign(1, {r0, P.colptr[r0]});
    path_primal.clear();
    bool found = false;
    while (!stack.empty() && !found) {
      auto& [r, q] = stack.back();
      if (q >= P.colptr[r + 1]) {
        stack.pop_back();
        if (!path_primal.empty()) path_primal.pop_back();
        continue;
      }
      const Int j = P.rowind[q];
      const double a = v[q];
      ++q;
      if (multiplier[j] || a == 0.0 || visited[j] == r0) continue;
      visited[j] = r0;
      path_primal.push_back(j);
      if (partner[j] < 0) {
        found = true;
      } else {
        const Int r2 = partner[j];
        stack.push_back({r2, P.colptr[r2]});
      }
    }
    if (!found) continue;
    // stack[k].first is matched to path_primal[k] along the path.
    for (size_t k = 0; k < path_primal.size(); ++k) {
      const Int r = stack[k].first, j = path_primal[k];
      partner[r] = j;
      partner[j] = r;
    }
  }
  std::vector<Int> group(static_cast<size_t>(n), -1);
  std::vector<std::vector<Int>> members;
  for (Int i = 0; i < n; ++i) {
    if (group[i] >= 0) continue;
    const Int g = static_cast<Int>(members.size());
    if (partner[i] >= 0) {
      const Int j = partner[i];
      const Int primal = multiplier[i] ? j : i, mult = multiplier[i] ? i : j;
      group[primal] = group[mult] = g;
      members.push_back({primal, mult});
    } else {
      group[i] = g;
      members.push_back({i});
    }
  }
  return orderGroups(P, group, static_cast<Int>(members.size()), members);
}

// Elimination tree and column counts of L for the permuted pattern.
void symbolic(const Pattern& P, const Int* perm, const Int* pinv, std::vector<Int>* parent, std::vector<Int>* colcount) {
  const Int n = P.n;
  parent->assign(static_cast<size_t>(n), -1);
  colcount->assign(static_cast<size_t>(n), 0);
  std::vector<Int> flag(static_cast<size_t>(n), -1);
  for (Int k = 0; k < n; ++k) {
    flag[k] = k;
    const Int col = perm[k];
    for (Int q = P.colptr[col]; q < P.colptr[col + 1]; ++q) {
      for (Int i = pinv[P.rowind[q]]; i < k && flag[i] != k; i = (*parent)[i]) {
        if ((*parent)[i] == -1) (*parent)[i] = k;
        ++(*colcount)[i];
        flag[i] = k;
      }
    }
  }
}

enum class Numeric { kOk, kZeroPivot };

// y[idx[p]] -= val[p] * a: the factorization's and the solves' inner loop (most of their time),
// unrolled by four; the indices of one column are distinct, so the four updates are independent.
inline void axpyScatter(const Int* __restrict idx, const double* __restrict val, Int len, double a,
                        double* __restrict y) {
  Int p = 0;
  for (; p + 4 <= len; p += 4) {
    const double v0 = y[idx[p]] - val[p] * a, v1 = y[idx[p + 1]] - val[p + 1] * a;
    const double v2 = y[idx[p + 2]] - val[p + 2] * a, v3 = y[idx[p + 3]] - val[p + 3] * a;
    y[idx[p]] = v0;
    y[idx[p + 1]] = v1;
    y[idx[p + 2]] = v2;
    y[idx[p + 3]] = v3;
  }
  for (; p < len; ++p) y[idx[p]] -= val[p] * a;
}

// sum_p val[p] * y[idx[p]], unrolled with four partial sums.
inline double dotGather(const Int* __restrict idx, const double* __restrict val, Int len, const double* __restrict y) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  Int p = 0;
  for (; p + 4 <= len; p += 4) {
    s0 += val[p] * y[idx[p]];
    s1 += val[p + 1] * y[idx[p + 1]];
    s2 += val[p + 2] * y[idx[p + 2]];
    s3 += val[p + 3] * y[idx[p + 3]];
  }
  for (; p < len; ++p) s0 += val[p] * y[idx[p]];
  return (s0 + s1) + (s2 + s3);
}

// Up-looking LDL^T of the permuted matrix: row k of L from a sparse triangular solve along the
// elimination tree. Lp has the column starts; Li, Lx are filled column by column.
Numeric numeric(const Pattern& P, const std::vector<double>& v, const Int* perm, const Int* pinv,
                const std::vector<Int>& parent, const Int* Lp, Int* Li, double* Lx, double* D, Int* negative,
                Int* failed_at) {
  const Int n = P.n;
  std::vector<double> y(static_cast<size_t>(n), 0.0);
  std::vector<Int> pattern(static_cast<size_t>(n)), flag(static_cast<size_t>(n), -1), fill(static_cast<size_t>(n), 0);
  const double tiny = 1e-14;  // the matrix is equilibrated: entries at most ~1
  *negative = 0;
  for (Int k = 0; k < n; ++k) {
    flag[k] = k;
    Int top = n;
    const Int col = perm[k];
    for (Int q = P.colptr[col]; q < P.colptr[col + 1]; ++q) {
      Int i = pinv[P.rowind[q]];
      if (i > k) continue;
      y[i] += v[q];
      Int len = 0;
      for (; flag[i] != k; i = parent[i]) {
        pattern[len++] = i;
        flag[i] = k;
      }
      while (len > 0) pattern[--top] = pattern[--len];
    }
    double d = y[k];
    double magnitude = std::abs(d);  // of the terms that make d: a pivot lost in their rounding is zero
    y[k] = 0.0;
    for (; top < n; ++top) {
      const Int i = pattern[top];
      const double yi = y[i];
      y[i] = 0.0;
      const Int end = Lp[i] + fill[i];
      axpyScatter(Li + Lp[i], Lx + Lp[i], end - Lp[i], yi, y.data());
      const double lki = yi / D[i];
      d -= lki * yi;
      magnitude += std::abs(lki * yi);
      Li[end] = k;
      Lx[end] = lki;
      ++fill[i];
    }
    if (!(std::abs(d) > tiny + 1e-11 * magnitude)) {  // also NaN
      *failed_at = k;
      return Numeric::kZeroPivot;
    }
    if (d < 0.0) ++*negative;
    D[k] = d;
  }
  return Numeric::kOk;
}

// The symbolic work of a factorization (the full pattern, the map from Ipopt's triplets into it,
// the elimination tree and the inverse order) is kept at the start of IW, which Ipopt leaves
// alone between factorizations; the pattern of L follows it. IKEEP[n + 1] holds a token that
// matches IW[1] while the cache is valid.
//   IW[0] offset of L's column pointers, IW[1] token, IW[2] n, IW[3] nz, IW[4] entries of the
//   pattern, IW[5..] column pointers (n + 1), row indices, triplet map (2 nz), tree (n), pinv (n).
constexpr Int kCacheHeader = 5;

int64_t cacheSize(const Pattern& P, Int nz) {
  return kCacheHeader + (P.n + 1) + static_cast<int64_t>(P.rowind.size()) + 2 * static_cast<int64_t>(nz) + 2 * P.n;
}

Int cacheToken(Int n, Int nz, int64_t entries) {
  const uint32_t h = 0x9e3779b9u ^ (static_cast<uint32_t>(n) * 2654435761u) ^ (static_cast<uint32_t>(nz) * 40503u) ^
                     static_cast<uint32_t>(entries);
  return static_cast<Int>(h | 1u);  // never 0 (0 = no cache)
}

void writeCache(const Pattern& P, Int nz, const std::vector<Int>& pinv, const std::vector<Int>& parent, Int header,
                Int* IW, Int* IKEEP) {
  const Int n = P.n;
  IW[0] = header;
  IW[1] = cacheToken(n, nz, static_cast<int64_t>(P.rowind.size()));
  IW[2] = n;
  IW[3] = nz;
  IW[4] = static_cast<Int>(P.rowind.size());
  Int* w = IW + kCacheHeader;
  w = std::copy(P.colptr.begin(), P.colptr.end(), w);
  w = std::copy(P.rowind.begin(), P.rowind.end(), w);
  w = std::copy(P.pos.begin(), P.pos.end(), w);
  w = std::copy(parent.begin(), parent.end(), w);
  std::copy(pinv.begin(), pinv.end(), w);
  IKEEP[n + 1] = IW[1];
}

bool readCache(const Int* IW, Int liw, const Int* IKEEP, Int n, Int nz, Pattern* P, std::vector<Int>* pinv,
               std::vector<Int>* parent) {
  if (liw < kCacheHeader || IKEEP[n + 1] == 0 || IW[1] != IKEEP[n + 1] || IW[2] != n || IW[3] != nz) return false;
  const int64_t entries = IW[4];
  if (entries < 0 || IW[1] != cacheToken(n, nz, entries)) return false;
  const int64_t size = kCacheHeader + (n + 1) + entries + 2 * static_cast<int64_t>(nz) + 2 * n;
  if (IW[0] != size || size + n + 1 > liw) return false;
  const Int* r = IW + kCacheHeader;
  P->n = n;
  P->colptr.assign(r, r + n + 1);
  r += n + 1;
  P->rowind.assign(r, r + entries);
  r += entries;
  P->pos.assign(r, r + 2 * static_cast<int64_t>(nz));
  r += 2 * static_cast<int64_t>(nz);
  parent->assign(r, r + n);
  r += n;
  pinv->assign(r, r + n);
  return true;
}

}  // namespace

extern "C" {

void stride_kkt_ldl_init(Int* icntl, double* cntl) {
  for (int k = 0; k < 30; ++k) icntl[k] = 0;
  for (int k = 0; k < 5; ++k) cntl[k] = 0.0;
  cntl[0] = 1e-8;
}

void stride_kkt_ldl_analyse(Int* N, Int* NZ, const Int* IRN, const Int* ICN, Int* /*IW*/, Int* /*LIW*/, Int* IKEEP, Int* /*IW1*/,
             Int* NSTEPS, Int* /*IFLAG*/, Int* /*ICNTL*/, double* /*CNTL*/, Int* INFO, double* OPS) {
  for (int k = 0; k < 20; ++k) INFO[k] = 0;
  const Int n = *N;
  const Pattern P = buildPattern(n, *NZ, IRN, ICN);
  const std::vector<Int> perm = structuralOrder(P);
  std::vector<Int> pinv(static_cast<size_t>(n)), parent, count;
  for (Int k = 0; k < n; ++k) pinv[perm[k]] = k;
  symbolic(P, perm.data(), pinv.data(), &parent, &count);
  double lnz = 0.0, ops = 0.0;
  for (Int c : count) {
    lnz += c;
    ops += static_cast<double>(c) * c;
  }
  for (Int k = 0; k < n; ++k) IKEEP[k] = perm[k];
  IKEEP[n] = 0;  // the order is structural only: remake it from the first values
  IKEEP[n + 1] = 0;  // no cached symbolic factorization yet
  // The order made from values may fill more: ask for twice the structural estimate.
  const double est = 2.0 * lnz + n;
  INFO[4] = static_cast<Int>(std::min(est + 2.0 * n, 2e9));       // reals: D, scaling and L
  INFO[5] = static_cast<Int>(std::min(est + 2.0 * n + 1.0 + static_cast<double>(cacheSize(P, *NZ)), 2e9));  // + cache
  *NSTEPS = std::max<Int>(n, 1);  // Ipopt sizes ma27cd's integer workspace with it (unused)
  if (OPS) *OPS = ops;
}

void stride_kkt_ldl_factor(Int* N, Int* NZ, const Int* IRN, const Int* ICN, double* A, Int* LA, Int* IW, Int* LIW, Int* IKEEP,
             Int* /*NSTEPS*/, Int* MAXFRT, Int* /*IW1*/, Int* /*ICNTL*/, double* CNTL, Int* INFO) {
  for (int k = 0; k < 20; ++k) INFO[k] = 0;
  const Int n = *N, nz = *NZ;
  *MAXFRT = std::max<Int>(n, 1);  // ma27cd's real workspace: the permuted right-hand side
  // Ipopt raises the pivot tolerance when it finds the solves inaccurate: then remake the order
  // from the current values at every factorization.
  const bool fresh_order_requested = CNTL[0] > 1e-6;
  bool order_from_values = IKEEP[n] == kOrderFromValues && !fresh_order_requested;
  Pattern P;
  std::vector<Int> pinv, parent;
  const bool cached = order_from_values && readCache(IW, *LIW, IKEEP, n, nz, &P, &pinv, &parent);
  if (!cached) P = buildPattern(n, nz, IRN, ICN);
  std::vector<double> v = scatterValues(P, nz, A);
  const std::vector<double> scaling = equilibrate(P, &v);
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!order_from_values) {
      const std::vector<Int> perm = valueOrder(P, v);
      std::copy(perm.begin(), perm.end(), IKEEP);
      IKEEP[n] = kOrderFromValues;
      order_from_values = true;
      attempt = 1;  // a fresh order gets no second try
    }
    const Int* perm = IKEEP;
    int64_t lnz = 0;
    Int* Lp = nullptr;
    if (cached && attempt == 0) {
      Lp = IW + IW[0];  // the pattern of L is the previous factorization's
      lnz = Lp[n];
    } else {
      std::vector<Int> count;
      pinv.assign(static_cast<size_t>(n), 0);
      for (Int k = 0; k < n; ++k) pinv[perm[k]] = k;
      symbolic(P, perm, pinv.data(), &parent, &count);
      for (Int c : count) lnz += c;
      const int64_t header = cacheSize(P, nz);
      const int64_t need_a = 2 * static_cast<int64_t>(n) + lnz, need_iw = header + (n + 1) + lnz + n;
      if (need_iw > *LIW) {
        INFO[0] = -3;
        INFO[1] = static_cast<Int>(std::min<int64_t>(need_iw, INT32_MAX));
        IKEEP[n + 1] = 0;
        return;
      }
      if (need_a > *LA) {
        INFO[0] = -4;
        INFO[1] = static_cast<Int>(std::min<int64_t>(need_a, INT32_MAX));
        IKEEP[n + 1] = 0;
        return;
      }
      writeCache(P, nz, pinv, parent, static_cast<Int>(header), IW, IKEEP);
      Lp = IW + header;
      Lp[0] = 0;
      for (Int k = 0; k < n; ++k) Lp[k + 1] = Lp[k] + count[k];
    }
    Int* Li = Lp + n + 1;
    Int* order = Li + lnz;
    std::copy(perm, perm + n, order);
    double* D = A;
    std::copy(scaling.begin(), scaling.end(), A + n);
    double* Lx = A + 2 * n;
    Int negative = 0, failed_at = -1;
    if (numeric(P, v, perm, pinv.data(), parent, Lp, Li, Lx, D, &negative, &failed_at) == Numeric::kOk) {
      INFO[14] = negative;
      INFO[1] = n;  // rank
      return;
    }
    if (attempt == 0) {
      order_from_values = false;  // the pairs were chosen on older values: choose again
      continue;
    }
    INFO[0] = 3;  // rank deficient: Ipopt perturbs the system and factors again
    INFO[1] = failed_at;
    INFO[14] = negative;
    return;
  }
}

void stride_kkt_ldl_solve(Int* N, double* A, Int* /*LA*/, Int* IW, Int* /*LIW*/, double* W, Int* /*MAXFRT*/, double* RHS,
             Int* /*IW1*/, Int* /*NSTEPS*/, Int* /*ICNTL*/, Int* INFO) {
  INFO[0] = 0;
  const Int n = *N;
  const Int* Lp = IW + IW[0];
  const Int* Li = Lp + n + 1;
  const Int* order = Li + Lp[n];
  const double* D = A;
  const double* S = A + n;
  const double* Lx = A + 2 * n;
  for (Int k = 0; k < n; ++k) W[k] = RHS[order[k]] * S[order[k]];
  for (Int j = 0; j < n; ++j) {
    const double wj = W[j];
    if (wj != 0.0) axpyScatter(Li + Lp[j], Lx + Lp[j], Lp[j + 1] - Lp[j], wj, W);
  }
  for (Int j = 0; j < n; ++j) W[j] /= D[j];
  for (Int j = n - 1; j >= 0; --j) {
    W[j] -= dotGather(Li + Lp[j], Lx + Lp[j], Lp[j + 1] - Lp[j], W);
  }
  for (Int k = 0; k < n; ++k) RHS[order[k]] = W[k] * S[order[k]];
}

int stride_kkt_ldl_marker() { return 1; }

// The names Ipopt's HSL loader looks up.
void ma27id_(Int* icntl, double* cntl) { stride_kkt_ldl_init(icntl, cntl); }
void ma27ad_(Int* N, Int* NZ, const Int* IRN, const Int* ICN, Int* IW, Int* LIW, Int* IKEEP, Int* IW1, Int* NSTEPS,
             Int* IFLAG, Int* ICNTL, double* CNTL, Int* INFO, double* OPS) {
  stride_kkt_ldl_analyse(N, NZ, IRN, ICN, IW, LIW, IKEEP, IW1, NSTEPS, IFLAG, ICNTL, CNTL, INFO, OPS);
}
void ma27bd_(Int* N, Int* NZ, const Int* IRN, const Int* ICN, double* A, Int* LA, Int* IW, Int* LIW, Int* IKEEP,
             Int* NSTEPS, Int* MAXFRT, Int* IW1, Int* ICNTL, double* CNTL, Int* INFO) {
  stride_kkt_ldl_factor(N, NZ, IRN, ICN, A, LA, IW, LIW, IKEEP, NSTEPS, MAXFRT, IW1, ICNTL, CNTL, INFO);
}
void ma27cd_(Int* N, double* A, Int* LA, Int* IW, Int* LIW, double* W, Int* MAXFRT, double* RHS, Int* IW1,
             Int* NSTEPS, Int* ICNTL, Int* INFO) {
  stride_kkt_ldl_solve(N, A, LA, IW, LIW, W, MAXFRT, RHS, IW1, NSTEPS, ICNTL, INFO);
}

}  // extern "C"
