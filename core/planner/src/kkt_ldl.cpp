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
// The factorization is supernodal and right-looking (see buildSymbolic): ~70-90 % of the flops are
// in a few large supernodes, done by dense kernels; the pivots are those of the scalar elimination in
// the same order, so the inertia count is unchanged.
// State between calls lives only in the arrays Ipopt owns (the MA27 contract):
//   IKEEP (3n): [0, n) elimination order, [n] kOrderFromValues when that order was made from values,
//     [n + 1] the token of the symbolic data in IW.
//   IW: the symbolic data (header, order, supernodes, their rows, the fan-out and triplet maps).
//   A:  [0, n) D, [n, 2n) the symmetric scaling (both in elimination order), then L's blocks.

#include <stride/planner/kkt_ldl.hpp>

#include <amd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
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

// Postorder of the elimination forest. Relabelling the order by it changes neither L's values
// nor its fill (any topological order of the tree gives the same factor), keeps a pair's primal
// row before its multiplier (its parent) and makes every subtree a contiguous range of columns.
// A child whose column is its parent's plus the diagonal (count one more) is visited last, so
// that the two end up adjacent and can share a supernode.
std::vector<Int> postorder(const std::vector<Int>& parent, const std::vector<Int>& count) {
  const Int n = static_cast<Int>(parent.size());
  std::vector<Int> head(static_cast<size_t>(n), -1), next(static_cast<size_t>(n), -1), chain(static_cast<size_t>(n), -1);
  std::vector<Int> post, stack;
  post.reserve(static_cast<size_t>(n));
  for (Int j = n - 1; j >= 0; --j) {
    const Int p = parent[j];
    if (p < 0) continue;
    if (chain[p] < 0 && count[j] == count[p] + 1) {
      chain[p] = j;
      continue;
    }
    next[j] = head[p];
    head[p] = j;
  }
  for (Int p = 0; p < n; ++p) {  // the chain child at the end of p's list
    if (chain[p] < 0) continue;
    Int* link = &head[p];
    while (*link >= 0) link = &next[*link];
    *link = chain[p];
  }
  for (Int root = 0; root < n; ++root) {
    if (parent[root] >= 0) continue;
    stack.assign(1, root);
    while (!stack.empty()) {
      const Int p = stack.back();
      const Int c = head[p];
      if (c < 0) {
        stack.pop_back();
        post.push_back(p);
      } else {
        head[p] = next[c];
        stack.push_back(c);
      }
    }
  }
  return post;
}

// The supernodal factorization's symbolic data, as one block of ints (it lives in Ipopt's IW
// between factorizations). A supernode is a run of columns f..f+k-1 whose columns of L share one
// row structure R (m rows, the k columns first); its part of L is a dense m x k column-major
// block in A. Numeric work is right-looking: once a supernode is factored, its update
// -L21 D L21^T goes column by column into the blocks of the supernodes owning those rows (the
// fan-out runs and `rel`, built below).
enum Slot : Int {
  kSize, kToken, kN, kNz, kNumSuper, kNumUniq, kLxSize, kMaxFront, kMaxUpdate,
  kOffPerm, kOffFirst, kOffRowPtr, kOffLxPtr, kOffRunPtr, kOffRuns, kOffRows, kOffRel,
  kOffTripUniq, kOffUniqPos, kOffUniqRow, kOffUniqCol, kOffUniqPtr, kHeader
};

Int blobToken(Int n, Int nz, Int size) {
  const uint32_t h = 0x9e3779b9u ^ (static_cast<uint32_t>(n) * 2654435761u) ^ (static_cast<uint32_t>(nz) * 40503u) ^
                     (static_cast<uint32_t>(size) * 2246822519u);
  return static_cast<Int>(h | 1u);  // never 0 (0 = no cache)
}

// Supernodes of the order perm (postordered here first) over the pattern P of the triplets.
// Returns the block described above; *final_perm gets the postordered order.
std::vector<Int> buildSymbolic(const Pattern& P, Int nz, const Int* irn, const Int* jcn, const std::vector<Int>& perm_in,
                               std::vector<Int>* final_perm) {
  const Int n = P.n;
  std::vector<Int> pinv(static_cast<size_t>(n)), parent, count;
  for (Int k = 0; k < n; ++k) pinv[perm_in[k]] = k;
  symbolic(P, perm_in.data(), pinv.data(), &parent, &count);
  const std::vector<Int> post = postorder(parent, count);
  std::vector<Int> perm(static_cast<size_t>(n));
  for (Int k = 0; k < n; ++k) perm[k] = perm_in[post[k]];
  for (Int k = 0; k < n; ++k) pinv[perm[k]] = k;
  symbolic(P, perm.data(), pinv.data(), &parent, &count);

  // Fundamental supernodes: column j joins j - 1 when j is its parent and L(:, j - 1) is
  // L(:, j) plus the diagonal. Then relaxed amalgamation: a supernode whose parent follows it is
  // merged into the parent when few explicit zeros come with it (more columns per dense block,
  // fewer fronts and update matrices; the thresholds are CHOLMOD's defaults).
  std::vector<Int> first;
  {
    struct Group {
      Int f, k, m;
      double nnz;
    };
    auto entries = [](double k, double m) { return k * m - k * (k - 1) / 2; };
    std::vector<Group> groups;
    for (Int j = 0; j < n;) {
      Int l = j + 1;
      while (l < n && parent[l - 1] == l && count[l - 1] == count[l] + 1) ++l;
      Group cur{j, l - j, (l - j) + count[l - 1], 0.0};
      cur.nnz = entries(cur.k, cur.m);
      while (!groups.empty()) {
        const Group& g = groups.back();
        const Int p = parent[g.f + g.k - 1];
        if (p < cur.f || p >= cur.f + cur.k) break;
        const Int k = g.k + cur.k, m = g.k + cur.m;
        const double total = entries(k, m), nnz = g.nnz + cur.nnz, zeros = (total - nnz) / total;
        if (!(k <= 4 || (k <= 16 && zeros < 0.8) || (k <= 48 && zeros < 0.1) || zeros < 0.05)) break;
        cur = Group{g.f, k, m, nnz};
        groups.pop_back();
      }
      groups.push_back(cur);
      j = l;
    }
    for (const Group& g : groups) first.push_back(g.f);
  }
  const Int ns = static_cast<Int>(first.size());
  first.push_back(n);
  std::vector<Int> super_of(static_cast<size_t>(n));
  for (Int s = 0; s < ns; ++s)
    for (Int j = first[s]; j < first[s + 1]; ++j) super_of[j] = s;
  std::vector<Int> sparent(static_cast<size_t>(ns), -1);
  for (Int s = 0; s < ns; ++s) {
    const Int p = parent[first[s + 1] - 1];
    sparent[s] = p >= 0 ? super_of[p] : -1;
  }
  std::vector<Int> child_ptr(static_cast<size_t>(ns) + 1, 0), children;
  for (Int s = 0; s < ns; ++s)
    if (sparent[s] >= 0) ++child_ptr[sparent[s] + 1];
  for (Int s = 0; s < ns; ++s) child_ptr[s + 1] += child_ptr[s];
  children.resize(static_cast<size_t>(child_ptr[ns]));
  {
    std::vector<Int> fillp(child_ptr.begin(), child_ptr.end() - 1);
    for (Int s = 0; s < ns; ++s)
      if (sparent[s] >= 0) children[fillp[sparent[s]]++] = s;
  }
  // Row structures, then each child's rows located in its parent's structure.
  std::vector<Int> row_ptr(static_cast<size_t>(ns) + 1, 0), rows;
  std::vector<Int> mark(static_cast<size_t>(n), -1);
  std::vector<Int> beyond;
  for (Int s = 0; s < ns; ++s) {
    const Int f = first[s], l = first[s + 1];
    beyond.clear();
    for (Int j = f; j < l; ++j) {
      const Int col = perm[j];
      for (Int q = P.colptr[col]; q < P.colptr[col + 1]; ++q) {
        const Int i = pinv[P.rowind[q]];
        if (i >= l && mark[i] != s) {
          mark[i] = s;
          beyond.push_back(i);
        }
      }
    }
    for (Int q = child_ptr[s]; q < child_ptr[s + 1]; ++q) {
      const Int c = children[q];
      const Int kc = first[c + 1] - first[c];
      for (Int p = row_ptr[c] + kc; p < row_ptr[c + 1]; ++p) {
        const Int i = rows[p];
        if (i >= l && mark[i] != s) {
          mark[i] = s;
          beyond.push_back(i);
        }
      }
    }
    std::sort(beyond.begin(), beyond.end());
    for (Int j = f; j < l; ++j) rows.push_back(j);
    rows.insert(rows.end(), beyond.begin(), beyond.end());
    row_ptr[s + 1] = static_cast<Int>(rows.size());
  }
  // Fan-out maps: supernode d's update (its rows beyond its columns, i.e. R_d[k..m)) goes to
  // the supernodes owning those rows as columns. One run per target t: the update columns
  // R_d[k + b .. k + e) are columns of t, and rel (mu - b entries) locates R_d[k + b .. m) in R_t.
  std::vector<Int> run_ptr(static_cast<size_t>(ns) + 1, 0), runs, rel;  // runs: (t, b, e, rel offset)
  for (Int d = 0; d < ns; ++d) {
    const Int k = first[d + 1] - first[d], m = row_ptr[d + 1] - row_ptr[d];
    const Int* R = rows.data() + row_ptr[d];
    for (Int b = 0; b < m - k;) {
      const Int t = super_of[R[k + b]];
      Int e = b + 1;
      while (e < m - k && R[k + e] < first[t + 1]) ++e;
      runs.insert(runs.end(), {t, b, e, static_cast<Int>(rel.size())});
      const Int* Rt = rows.data() + row_ptr[t];
      const Int mt = row_ptr[t + 1] - row_ptr[t];
      Int at = 0;
      for (Int i = k + b; i < m; ++i) {  // both sorted: one merge walk
        while (at < mt && Rt[at] < R[i]) ++at;
        rel.push_back(at);
      }
      b = e;
    }
    run_ptr[d + 1] = static_cast<Int>(runs.size() / 4);
  }
  std::vector<Int> lx_ptr(static_cast<size_t>(ns) + 1, 0);
  Int max_front = 0, max_update = 0;
  for (Int s = 0; s < ns; ++s) {
    const int64_t m = row_ptr[s + 1] - row_ptr[s], k = first[s + 1] - first[s];
    lx_ptr[s + 1] = static_cast<Int>(lx_ptr[s] + m * k);
    max_front = std::max<Int>(max_front, static_cast<Int>(m));
    max_update = std::max<Int>(max_update, static_cast<Int>(m - k));
  }
  // Where each triplet's value goes in the blocks; duplicates share one unique entry.
  std::vector<Int> trip_uniq(static_cast<size_t>(nz), -1), uniq_pos, uniq_row, uniq_col;
  std::vector<Int> pos_uniq(static_cast<size_t>(lx_ptr[ns]), -1);
  for (Int t = 0; t < nz; ++t) {
    const Int r = irn[t] - 1, c = jcn[t] - 1;
    if (r < 0 || r >= n || c < 0 || c >= n) continue;  // MA27 ignores out-of-range entries
    const Int i = pinv[r], j = pinv[c];
    const Int lo = std::min(i, j), hi = std::max(i, j);
    const Int s = super_of[lo];
    const Int* R = rows.data() + row_ptr[s];
    const Int m = row_ptr[s + 1] - row_ptr[s];
    const Int at = static_cast<Int>(std::lower_bound(R, R + m, hi) - R);
    const Int pos = lx_ptr[s] + (lo - first[s]) * m + at;
    if (pos_uniq[pos] < 0) {
      pos_uniq[pos] = static_cast<Int>(uniq_pos.size());
      uniq_pos.push_back(pos);
      uniq_row.push_back(hi);
      uniq_col.push_back(lo);
    }
    trip_uniq[t] = pos_uniq[pos];
  }
  const Int nu = static_cast<Int>(uniq_pos.size());
  {  // number the unique entries by position, so that each supernode's form one range
    std::vector<Int> by_pos(static_cast<size_t>(nu)), renumber(static_cast<size_t>(nu));
    for (Int u = 0; u < nu; ++u) by_pos[u] = u;
    std::sort(by_pos.begin(), by_pos.end(), [&](Int a, Int b) { return uniq_pos[a] < uniq_pos[b]; });
    std::vector<Int> p2(static_cast<size_t>(nu)), r2(static_cast<size_t>(nu)), c2(static_cast<size_t>(nu));
    for (Int q = 0; q < nu; ++q) {
      renumber[by_pos[q]] = q;
      p2[q] = uniq_pos[by_pos[q]];
      r2[q] = uniq_row[by_pos[q]];
      c2[q] = uniq_col[by_pos[q]];
    }
    uniq_pos.swap(p2);
    uniq_row.swap(r2);
    uniq_col.swap(c2);
    for (Int& t : trip_uniq)
      if (t >= 0) t = renumber[t];
  }
  std::vector<Int> uniq_ptr(static_cast<size_t>(ns) + 1, 0);
  for (Int u = 0; u < nu; ++u) ++uniq_ptr[super_of[uniq_col[u]] + 1];
  for (Int q = 0; q < ns; ++q) uniq_ptr[q + 1] += uniq_ptr[q];

  std::vector<Int> blob(kHeader, 0);
  auto put = [&](Slot slot, const std::vector<Int>& v) {
    blob[slot] = static_cast<Int>(blob.size());
    blob.insert(blob.end(), v.begin(), v.end());
  };
  put(kOffPerm, perm);
  put(kOffFirst, first);
  put(kOffRowPtr, row_ptr);
  put(kOffLxPtr, lx_ptr);
  put(kOffRunPtr, run_ptr);
  put(kOffRuns, runs);
  put(kOffRows, rows);
  put(kOffRel, rel);
  put(kOffTripUniq, trip_uniq);
  put(kOffUniqPos, uniq_pos);
  put(kOffUniqRow, uniq_row);
  put(kOffUniqCol, uniq_col);
  put(kOffUniqPtr, uniq_ptr);
  blob[kSize] = static_cast<Int>(blob.size());
  blob[kN] = n;
  blob[kNz] = nz;
  blob[kNumSuper] = ns;
  blob[kNumUniq] = nu;
  blob[kLxSize] = lx_ptr[ns];
  blob[kMaxFront] = max_front;
  blob[kMaxUpdate] = max_update;
  blob[kToken] = blobToken(n, nz, blob[kSize]);
  *final_perm = perm;
  return blob;
}

bool blobValid(const Int* IW, Int liw, const Int* IKEEP, Int n, Int nz) {
  if (liw < kHeader || IKEEP[n + 1] == 0 || IW[kToken] != IKEEP[n + 1]) return false;
  if (IW[kN] != n || IW[kNz] != nz || IW[kSize] < kHeader || IW[kSize] > liw) return false;
  return IW[kToken] == blobToken(n, nz, IW[kSize]);
}

// The dense kernels (most of the time). Cloned for x86-64-v3 (AVX2/FMA), chosen at load time by
// the CPU's features; the default clone runs anywhere. Not "arch=haswell": GCC dispatches that
// clone on the CPU model being Haswell exactly, so this machine's Xeon (and any newer CPU) ran
// the SSE2 default, while valgrind's emulated CPU took the Haswell clone.
#define STRIDE_KKT_KERNEL __attribute__((target_clones("arch=x86-64-v3", "default")))

// dst[i] -= sum_j coef[j] * src[j * ld + i], i < len, j < ncols; eight columns per pass over dst.
STRIDE_KKT_KERNEL void subtractColumns(double* __restrict dst, Int len, const double* __restrict src, Int ld,
                                       const double* __restrict coef, Int ncols) {
  Int j = 0;
  for (; j + 8 <= ncols; j += 8) {
    const double c0 = coef[j], c1 = coef[j + 1], c2 = coef[j + 2], c3 = coef[j + 3];
    const double c4 = coef[j + 4], c5 = coef[j + 5], c6 = coef[j + 6], c7 = coef[j + 7];
    const double* a0 = src + static_cast<size_t>(j) * ld;
    const double* a1 = a0 + ld;
    const double* a2 = a1 + ld;
    const double* a3 = a2 + ld;
    const double* a4 = a3 + ld;
    const double* a5 = a4 + ld;
    const double* a6 = a5 + ld;
    const double* a7 = a6 + ld;
    for (Int i = 0; i < len; ++i)
      dst[i] -= ((c0 * a0[i] + c1 * a1[i]) + (c2 * a2[i] + c3 * a3[i])) +
                ((c4 * a4[i] + c5 * a5[i]) + (c6 * a6[i] + c7 * a7[i]));
  }
  if (j + 4 <= ncols) {
    const double c0 = coef[j], c1 = coef[j + 1], c2 = coef[j + 2], c3 = coef[j + 3];
    const double* a0 = src + static_cast<size_t>(j) * ld;
    const double* a1 = a0 + ld;
    const double* a2 = a1 + ld;
    const double* a3 = a2 + ld;
    for (Int i = 0; i < len; ++i) dst[i] -= (c0 * a0[i] + c1 * a1[i]) + (c2 * a2[i] + c3 * a3[i]);
    j += 4;
  }
  if (j + 2 <= ncols) {
    const double c0 = coef[j], c1 = coef[j + 1];
    const double* a0 = src + static_cast<size_t>(j) * ld;
    const double* a1 = a0 + ld;
    for (Int i = 0; i < len; ++i) dst[i] -= c0 * a0[i] + c1 * a1[i];
    j += 2;
  }
  if (j < ncols) {
    const double c0 = coef[j];
    const double* a0 = src + static_cast<size_t>(j) * ld;
    for (Int i = 0; i < len; ++i) dst[i] -= c0 * a0[i];
  }
}

// out[j] = sum_i src[j * ld + i] * x[i], i < len, j < ncols; four columns per pass over x.
STRIDE_KKT_KERNEL void transposedProduct(double* __restrict out, Int len, const double* __restrict src, Int ld,
                                         const double* __restrict x, Int ncols) {
  Int j = 0;
  for (; j + 4 <= ncols; j += 4) {
    const double* a0 = src + static_cast<size_t>(j) * ld;
    const double* a1 = a0 + ld;
    const double* a2 = a1 + ld;
    const double* a3 = a2 + ld;
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
#pragma omp simd reduction(+ : s0, s1, s2, s3)
    for (Int i = 0; i < len; ++i) {
      s0 += a0[i] * x[i];
      s1 += a1[i] * x[i];
      s2 += a2[i] * x[i];
      s3 += a3[i] * x[i];
    }
    out[j] = s0;
    out[j + 1] = s1;
    out[j + 2] = s2;
    out[j + 3] = s3;
  }
  for (; j < ncols; ++j) {
    const double* a = src + static_cast<size_t>(j) * ld;
    double sum = 0.0;
#pragma omp simd reduction(+ : sum)
    for (Int i = 0; i < len; ++i) sum += a[i] * x[i];
    out[j] = sum;
  }
}

// d_q[i] -= sum_j src[j * ld + i] * coef[q * ncols + j] for the four columns q < 4, i < len: a
// register-blocked rank-ncols update (8 x 4 and 4 x 4 tiles), each source element loaded once
// for four products rather than once per product.
typedef double V4 __attribute__((vector_size(32)));
// Unaligned 4-double loads and stores (macros: a function returning V4 would change the ABI of the
// default clone).
#define STRIDE_LOAD4(v, p) std::memcpy(&(v), (p), sizeof(V4))
#define STRIDE_SUB_STORE4(p, acc)      \
  do {                                 \
    V4 t_;                             \
    std::memcpy(&t_, (p), sizeof(V4)); \
    t_ -= (acc);                       \
    std::memcpy((p), &t_, sizeof(V4)); \
  } while (0)
STRIDE_KKT_KERNEL void subtractProducts4(double* __restrict d0, double* __restrict d1, double* __restrict d2,
                                         double* __restrict d3, Int len, const double* __restrict src, Int ld,
                                         const double* __restrict coef, Int ncols) {
  const double* c0 = coef;
  const double* c1 = coef + ncols;
  const double* c2 = coef + 2 * ncols;
  const double* c3 = coef + 3 * ncols;
  Int i = 0;
  for (; i + 8 <= len; i += 8) {
    V4 a0 = {0, 0, 0, 0}, a1 = a0, b0 = a0, b1 = a0, e0 = a0, e1 = a0, g0 = a0, g1 = a0;
    for (Int j = 0; j < ncols; ++j) {
      const double* s = src + static_cast<size_t>(j) * ld + i;
      V4 x0, x1;
      STRIDE_LOAD4(x0, s);
      STRIDE_LOAD4(x1, s + 4);
      const double w0 = c0[j], w1 = c1[j], w2 = c2[j], w3 = c3[j];
      a0 += x0 * w0;
      a1 += x1 * w0;
      b0 += x0 * w1;
      b1 += x1 * w1;
      e0 += x0 * w2;
      e1 += x1 * w2;
      g0 += x0 * w3;
      g1 += x1 * w3;
    }
    STRIDE_SUB_STORE4(d0 + i, a0);
    STRIDE_SUB_STORE4(d0 + i + 4, a1);
    STRIDE_SUB_STORE4(d1 + i, b0);
    STRIDE_SUB_STORE4(d1 + i + 4, b1);
    STRIDE_SUB_STORE4(d2 + i, e0);
    STRIDE_SUB_STORE4(d2 + i + 4, e1);
    STRIDE_SUB_STORE4(d3 + i, g0);
    STRIDE_SUB_STORE4(d3 + i + 4, g1);
  }
  for (; i + 4 <= len; i += 4) {
    V4 a0 = {0, 0, 0, 0}, b0 = a0, e0 = a0, g0 = a0;
    for (Int j = 0; j < ncols; ++j) {
      V4 x0;
      STRIDE_LOAD4(x0, src + static_cast<size_t>(j) * ld + i);
      a0 += x0 * c0[j];
      b0 += x0 * c1[j];
      e0 += x0 * c2[j];
      g0 += x0 * c3[j];
    }
    STRIDE_SUB_STORE4(d0 + i, a0);
    STRIDE_SUB_STORE4(d1 + i, b0);
    STRIDE_SUB_STORE4(d2 + i, e0);
    STRIDE_SUB_STORE4(d3 + i, g0);
  }
  for (; i < len; ++i) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    for (Int j = 0; j < ncols; ++j) {
      const double x = src[static_cast<size_t>(j) * ld + i];
      s0 += x * c0[j];
      s1 += x * c1[j];
      s2 += x * c2[j];
      s3 += x * c3[j];
    }
    d0[i] -= s0;
    d1[i] -= s1;
    d2[i] -= s2;
    d3[i] -= s3;
  }
}

enum class Numeric { kOk, kZeroPivot };

// Supernodal LDL^T without pivoting over the supernodes of `blob`, right-looking: a factored
// supernode's update goes straight into the blocks of the supernodes it updates (each update
// entry moves once). vals: Ipopt's nz triplet values. Writes D (n), the symmetric scaling S (n,
// both in the permuted order) and the blocks Lx.
Numeric numeric(const Int* blob, const double* vals, double* D, double* S, double* Lx, Int* negative, Int* failed_at) {
  const Int n = blob[kN], nz = blob[kNz], ns = blob[kNumSuper], nu = blob[kNumUniq];
  const Int* first = blob + blob[kOffFirst];
  const Int* row_ptr = blob + blob[kOffRowPtr];
  const Int* lx_ptr = blob + blob[kOffLxPtr];
  const Int* run_ptr = blob + blob[kOffRunPtr];
  const Int* runs = blob + blob[kOffRuns];
  const Int* rows = blob + blob[kOffRows];
  const Int* rel = blob + blob[kOffRel];
  const Int* trip_uniq = blob + blob[kOffTripUniq];
  const Int* uniq_pos = blob + blob[kOffUniqPos];
  const Int* uniq_row = blob + blob[kOffUniqRow];
  const Int* uniq_col = blob + blob[kOffUniqCol];

  std::vector<double> uv(static_cast<size_t>(nu), 0.0);
  for (Int t = 0; t < nz; ++t)
    if (trip_uniq[t] >= 0) uv[trip_uniq[t]] += vals[t];
  // Symmetric scaling S_j = 1 / sqrt(max_i |a_ij|) (one Ruiz pass): every entry of diag(S) A
  // diag(S) is at most 1 (|a_ij| <= sqrt(m_i m_j)). The barrier terms span many orders of
  // magnitude near convergence; the scaling keeps the pivot test meaningful. Without pivoting the
  // factorization is otherwise scale-invariant: more passes (4 before) changed no pivot sign and
  // cost ~0.7 M instructions per factorization. The unique entries come sorted by column, so a
  // column's maximum stays in a register and only the row maxima go through memory.
  std::vector<double> rowmax(static_cast<size_t>(n), 0.0);
  for (Int u = 0; u < nu;) {
    const Int c = uniq_col[u];
    double cmax = rowmax[c];
    for (; u < nu && uniq_col[u] == c; ++u) {
      const double a = std::abs(uv[u]);
      const Int r = uniq_row[u];
      rowmax[r] = std::max(rowmax[r], a);
      cmax = std::max(cmax, a);
    }
    rowmax[c] = cmax;
  }
  for (Int j = 0; j < n; ++j) {
    const double m = rowmax[j];
    S[j] = m > 0.0 && std::isfinite(m) ? 1.0 / std::sqrt(m) : 1.0;
  }
  // Blocks zero (all of them, in one pass: the strict upper part of a diagonal block is never read
  // but the four-column updates store into it), then A.
  // magnitude[i]: of the terms that make pivot i, so a pivot lost in their rounding counts as zero.
  std::vector<double> magnitude(static_cast<size_t>(n), 0.0);
  std::fill(Lx, Lx + lx_ptr[ns], 0.0);
  for (Int u = 0; u < nu; ++u) {
    const Int r = uniq_row[u], c = uniq_col[u];
    const double a = uv[u] * (S[r] * S[c]);
    Lx[uniq_pos[u]] = a;
    if (r == c) magnitude[r] = std::abs(a);
  }
  const double tiny = 1e-14;  // the matrix is equilibrated: entries at most ~1
  // Scratch, not initialized: every entry is written before it is read.
  const std::unique_ptr<double[]> update(new double[4 * (static_cast<size_t>(blob[kMaxUpdate]) + 1)]);
  const std::unique_ptr<double[]> coef(new double[4 * (static_cast<size_t>(blob[kMaxFront]) + 1)]);
  *negative = 0;
  for (Int s = 0; s < ns; ++s) {
    const Int f = first[s], k = first[s + 1] - f, m = row_ptr[s + 1] - row_ptr[s], mu = m - k;
    const Int* R = rows + row_ptr[s];
    double* B = Lx + lx_ptr[s];
    // Dense LDL^T of the block's k columns, left-looking: column c takes the updates of the
    // columns before it, then gives its pivot.
    for (Int c = 0; c < k; ++c) {
      double* bc = B + static_cast<size_t>(c) * m;
      for (Int j = 0; j < c; ++j) coef[j] = B[static_cast<size_t>(j) * m + c] * D[f + j];
      subtractColumns(bc + c, m - c, B + c, m, coef.get(), c);
      const double d = bc[c];
      if (!(std::abs(d) > tiny + 1e-11 * magnitude[f + c])) {  // also NaN
        *failed_at = f + c;
        return Numeric::kZeroPivot;
      }
      if (d < 0.0) ++*negative;
      D[f + c] = d;
      const double inv = 1.0 / d;
      for (Int i = c + 1; i < m; ++i) {
        const double y = bc[i], l = y * inv;
        magnitude[R[i]] += std::abs(l * y);
        bc[i] = l;
      }
    }
    if (mu == 0) continue;
    if (k <= 2) {  // one or two columns: their update goes straight into place
      const double* l0 = B + k;
      const double* l1 = k == 2 ? B + m + k : l0;
      const double d0 = D[f], d1 = k == 2 ? D[f + 1] : 0.0;
      for (Int r = run_ptr[s]; r < run_ptr[s + 1]; ++r) {
        const Int t = runs[4 * r], b = runs[4 * r + 1], e = runs[4 * r + 2];
        const Int* rr = rel + runs[4 * r + 3];
        const Int mt = row_ptr[t + 1] - row_ptr[t], ft = first[t];
        double* Bt = Lx + lx_ptr[t];
        const bool run_of_rows = rr[mu - 1 - b] - rr[0] == mu - 1 - b;
        for (Int jj = b; jj < e; ++jj) {
          double* dst = Bt + static_cast<size_t>(R[k + jj] - ft) * mt;
          const Int* rj = rr + (jj - b);
          const Int len = mu - jj;
          const double c0 = l0[jj] * d0, c1 = l1[jj] * d1;
          const double* a0 = l0 + jj;
          const double* a1 = l1 + jj;
          if (run_of_rows) {
            double* d = dst + rj[0];
            for (Int i = 0; i < len; ++i) d[i] -= c0 * a0[i] + c1 * a1[i];
          } else {
            for (Int i = 0; i < len; ++i) dst[rj[i]] -= c0 * a0[i] + c1 * a1[i];
          }
        }
      }
      continue;
    }
    // The update -L21 D L21^T, four target columns at a time (subtractProducts4), then column by
    // column: straight into the target block where the rows are a run of the target's rows, else
    // through scratch columns.
    double* col = update.get();
    for (Int r = run_ptr[s]; r < run_ptr[s + 1]; ++r) {
      const Int t = runs[4 * r], b = runs[4 * r + 1], e = runs[4 * r + 2];
      const Int* rr = rel + runs[4 * r + 3];  // rr[i - b]: position of R[k + i] in R_t
      const Int mt = row_ptr[t + 1] - row_ptr[t], ft = first[t];
      double* Bt = Lx + lx_ptr[t];
      const bool run_of_rows = rr[mu - 1 - b] - rr[0] == mu - 1 - b;
      Int jj = b;
      for (; jj + 4 <= e; jj += 4) {
        double* c4 = coef.get();
        for (Int q = 0; q < 4; ++q)
          for (Int j = 0; j < k; ++j) c4[q * k + j] = B[static_cast<size_t>(j) * m + k + jj + q] * D[f + j];
        double* dst[4];
        for (Int q = 0; q < 4; ++q) dst[q] = Bt + static_cast<size_t>(R[k + jj + q] - ft) * mt;
        const Int* rj = rr + (jj - b);
        const Int len = mu - jj;  // rows jj.. of the update
        const double* src = B + k + jj;
        // Column jj + q takes rows jj + q.. only; its rows jj.. jj + q - 1 are columns of t before
        // it, i.e. the strict upper part of t's diagonal block, which is never read: the whole
        // 4-column block is computed and stored.
        if (run_of_rows) {
          const Int p = rj[0];
          subtractProducts4(dst[0] + p, dst[1] + p, dst[2] + p, dst[3] + p, len, src, m, c4, k);
        } else {
          std::fill(col, col + 4 * static_cast<size_t>(len), 0.0);
          subtractProducts4(col, col + len, col + 2 * len, col + 3 * len, len, src, m, c4, k);
          for (Int q = 0; q < 4; ++q) {
            const double* cq = col + static_cast<size_t>(q) * len;
            double* dq = dst[q];
            for (Int i = q; i < len; ++i) dq[rj[i]] += cq[i];
          }
        }
      }
      for (; jj < e; ++jj) {
        for (Int j = 0; j < k; ++j) coef[j] = B[static_cast<size_t>(j) * m + k + jj] * D[f + j];
        double* dst = Bt + static_cast<size_t>(R[k + jj] - ft) * mt;
        const Int* rj = rr + (jj - b);
        const Int len = mu - jj;
        if (run_of_rows) {
          subtractColumns(dst + rj[0], len, B + k + jj, m, coef.get(), k);
        } else {
          std::fill(col, col + len, 0.0);
          subtractColumns(col, len, B + k + jj, m, coef.get(), k);
          for (Int i = 0; i < len; ++i) dst[rj[i]] += col[i];
        }
      }
    }
  }
  return Numeric::kOk;
}

// Plain AMD on the pattern (no values yet): only to size the arrays before the first values come.
std::vector<Int> structuralOrder(const Pattern& P) {
  std::vector<Int> group(static_cast<size_t>(P.n));
  std::vector<std::vector<Int>> members(static_cast<size_t>(P.n));
  for (Int i = 0; i < P.n; ++i) {
    group[i] = i;
    members[i] = {i};
  }
  return orderGroups(P, group, P.n, members);
}

// Symbolic analyses kept per process, by pattern. Ipopt makes a fresh solver (and analysis) for
// every solve, but a planner of one layout sends the same KKT pattern every time (the MPC's
// cycles, the bench's runs): the order and the supernodal structure made from the first values
// seen for a pattern serve the later solves. They are only an elimination order: when a cached
// order meets a zero pivot, the factorization makes a fresh one from the current values, as it
// does within a solve. The analysis costs ~36 M instructions on trot_1.2s_flat's 1021-row system
// (structural AMD for the sizes, the value-based pairing and AMD, supernodes, fan-out maps),
// about 10 % of a whole solve.
struct CachedSymbolic {
  Int n = 0, nz = 0;
  std::vector<Int> irn, icn, perm, blob;
  uint64_t used = 0;
};
constexpr size_t kCachedPatterns = 8;
std::mutex g_cache_mutex;
std::vector<CachedSymbolic> g_cache;
uint64_t g_cache_clock = 0;
int g_cache_hits = 0;

bool samePattern(const CachedSymbolic& c, Int n, Int nz, const Int* irn, const Int* icn) {
  return c.n == n && c.nz == nz && std::equal(c.irn.begin(), c.irn.end(), irn) && std::equal(c.icn.begin(), c.icn.end(), icn);
}

// The cached order and symbolic data of a pattern (perm empty: none). With want_perm, only an
// entry made for that order.
bool findCached(Int n, Int nz, const Int* irn, const Int* icn, const Int* want_perm, std::vector<Int>* perm,
                std::vector<Int>* blob) {
  const std::lock_guard<std::mutex> lock(g_cache_mutex);
  for (CachedSymbolic& c : g_cache) {
    if (!samePattern(c, n, nz, irn, icn)) continue;
    if (want_perm && !std::equal(c.perm.begin(), c.perm.end(), want_perm)) return false;
    c.used = ++g_cache_clock;
    ++g_cache_hits;
    if (perm) *perm = c.perm;
    if (blob) *blob = c.blob;
    return true;
  }
  return false;
}

void storeCached(Int n, Int nz, const Int* irn, const Int* icn, const std::vector<Int>& perm, const std::vector<Int>& blob) {
  const std::lock_guard<std::mutex> lock(g_cache_mutex);
  CachedSymbolic* slot = nullptr;
  for (CachedSymbolic& c : g_cache)
    if (samePattern(c, n, nz, irn, icn)) slot = &c;
  if (!slot && g_cache.size() < kCachedPatterns) slot = &g_cache.emplace_back();
  if (!slot)
    slot = &*std::min_element(g_cache.begin(), g_cache.end(),
                              [](const CachedSymbolic& a, const CachedSymbolic& b) { return a.used < b.used; });
  slot->n = n;
  slot->nz = nz;
  slot->irn.assign(irn, irn + nz);
  slot->icn.assign(icn, icn + nz);
  slot->perm = perm;
  slot->blob = blob;
  slot->used = ++g_cache_clock;
}

}  // namespace

extern "C" {

void stride_kkt_ldl_clear_cache() {
  const std::lock_guard<std::mutex> lock(g_cache_mutex);
  g_cache.clear();
  g_cache_hits = 0;
}

int stride_kkt_ldl_cache_hits() {
  const std::lock_guard<std::mutex> lock(g_cache_mutex);
  return g_cache_hits;
}

void stride_kkt_ldl_init(Int* icntl, double* cntl) {
  for (int k = 0; k < 30; ++k) icntl[k] = 0;
  for (int k = 0; k < 5; ++k) cntl[k] = 0.0;
  cntl[0] = 1e-8;
}

void stride_kkt_ldl_analyse(Int* N, Int* NZ, const Int* IRN, const Int* ICN, Int* /*IW*/, Int* /*LIW*/, Int* IKEEP, Int* /*IW1*/,
             Int* NSTEPS, Int* /*IFLAG*/, Int* /*ICNTL*/, double* /*CNTL*/, Int* INFO, double* OPS) {
  for (int k = 0; k < 20; ++k) INFO[k] = 0;
  const Int n = *N;
  *NSTEPS = std::max<Int>(n, 1);  // Ipopt sizes ma27cd's integer workspace with it (unused)
  std::vector<Int> cached_perm, cached_blob;
  if (findCached(n, *NZ, IRN, ICN, nullptr, &cached_perm, &cached_blob)) {
    // A pattern seen before: its order, and the exact sizes of its factor and symbolic data.
    std::copy(cached_perm.begin(), cached_perm.end(), IKEEP);
    IKEEP[n] = kOrderFromValues;
    IKEEP[n + 1] = 0;  // the symbolic data goes into IW at the first factorization
    INFO[4] = 2 * n + cached_blob[kLxSize];
    INFO[5] = cached_blob[kSize];
    if (OPS) *OPS = static_cast<double>(cached_blob[kLxSize]);
    return;
  }
  const Pattern P = buildPattern(n, *NZ, IRN, ICN);
  // Only sizes are needed here (the order used is made from the first values): L's column
  // counts in a structural AMD order.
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
  IKEEP[n] = 0;      // the order is structural only: remake it from the first values
  IKEEP[n + 1] = 0;  // no symbolic data in IW yet
  // The order made from values fills more (~1.5x here) and the supernodes' blocks add explicit
  // zeros: ask for 3x (Ipopt multiplies by its ma27_*_init_factor, 5, and grows the arrays when
  // a factorization still asks for more).
  const double nd = n, nzd = *NZ;
  INFO[4] = static_cast<Int>(std::min(3.0 * (lnz + nd) + 2.0 * nd, 2e9));  // reals: D, scaling and L
  INFO[5] = static_cast<Int>(std::min(kHeader + 10.0 * nd + 6.0 * (lnz + nd) + 4.0 * nzd, 2e9));  // the symbolic data
  if (OPS) *OPS = ops;
}

void stride_kkt_ldl_factor(Int* N, Int* NZ, const Int* IRN, const Int* ICN, double* A, Int* LA, Int* IW, Int* LIW, Int* IKEEP,
             Int* /*NSTEPS*/, Int* MAXFRT, Int* /*IW1*/, Int* /*ICNTL*/, double* CNTL, Int* INFO) {
  for (int k = 0; k < 20; ++k) INFO[k] = 0;
  const Int n = *N, nz = *NZ;
  // Ipopt raises the pivot tolerance when it finds the solves inaccurate: then remake the order
  // from the current values at every factorization.
  const bool fresh_order_requested = CNTL[0] > 1e-6;
  bool order_from_values = IKEEP[n] == kOrderFromValues && !fresh_order_requested;
  bool have_symbolic = order_from_values && blobValid(IW, *LIW, IKEEP, n, nz);
  const std::vector<double> vals(A, A + nz);  // A is overwritten by the factor
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!have_symbolic) {
      std::vector<Int> perm, blob;
      // The symbolic data of this order, when an earlier solve made it for this pattern.
      if (!(order_from_values && findCached(n, nz, IRN, ICN, IKEEP, &perm, &blob))) {
        const Pattern P = buildPattern(n, nz, IRN, ICN);
        std::vector<Int> order(IKEEP, IKEEP + n);
        if (!order_from_values) {
          std::vector<double> v = scatterValues(P, nz, vals.data());
          equilibrate(P, &v);
          order = valueOrder(P, v);
          order_from_values = true;
          attempt = 1;  // a fresh order gets no second try
        }
        blob = buildSymbolic(P, nz, IRN, ICN, order, &perm);
        storeCached(n, nz, IRN, ICN, perm, blob);
      }
      std::copy(perm.begin(), perm.end(), IKEEP);
      IKEEP[n] = kOrderFromValues;
      IKEEP[n + 1] = 0;
      if (blob[kSize] > *LIW) {
        INFO[0] = -3;
        INFO[1] = blob[kSize];
        return;
      }
      const int64_t need_a = 2 * static_cast<int64_t>(n) + blob[kLxSize];
      if (need_a > *LA || nz > *LA) {
        INFO[0] = -4;
        INFO[1] = static_cast<Int>(std::min<int64_t>(std::max<int64_t>(need_a, nz), INT32_MAX));
        return;
      }
      std::copy(blob.begin(), blob.end(), IW);
      IKEEP[n + 1] = blob[kToken];
      have_symbolic = true;
    }
    *MAXFRT = n + 2 * std::max<Int>(IW[kMaxFront], 1);  // ma27cd's real workspace: the permuted rhs + 2 fronts
    Int negative = 0, failed_at = -1;
    if (numeric(IW, vals.data(), A, A + n, A + 2 * n, &negative, &failed_at) == Numeric::kOk) {
      INFO[14] = negative;
      INFO[1] = n;  // rank
      return;
    }
    if (attempt == 0) {
      order_from_values = false;  // the pairs were chosen on older values: choose again
      have_symbolic = false;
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
  const Int* blob = IW;
  const Int ns = blob[kNumSuper];
  const Int* perm = blob + blob[kOffPerm];
  const Int* first = blob + blob[kOffFirst];
  const Int* row_ptr = blob + blob[kOffRowPtr];
  const Int* lx_ptr = blob + blob[kOffLxPtr];
  const Int* rows = blob + blob[kOffRows];
  const double* D = A;
  const double* S = A + n;
  const double* Lx = A + 2 * n;
  double* tmp = W + n;               // one front's rows beyond its columns
  double* sums = W + n + blob[kMaxFront];  // one value per column of a front
  for (Int k = 0; k < n; ++k) W[k] = RHS[perm[k]] * S[k];
  for (Int s = 0; s < ns; ++s) {  // L y = b
    const Int f = first[s], k = first[s + 1] - f, m = row_ptr[s + 1] - row_ptr[s], mu = m - k;
    const double* B = Lx + lx_ptr[s];
    double* x = W + f;
    for (Int j = 0; j + 1 < k; ++j)
      if (x[j] != 0.0) subtractColumns(x + j + 1, k - j - 1, B + static_cast<size_t>(j) * m + j + 1, m, x + j, 1);
    if (mu == 0) continue;
    const Int* R = rows + row_ptr[s] + k;
    if (k == 1) {  // one column: straight into place
      const double x0 = x[0];
      const double* b0 = B + 1;
      if (x0 != 0.0)
        for (Int i = 0; i < mu; ++i) W[R[i]] -= b0[i] * x0;
      continue;
    }
    std::fill(tmp, tmp + mu, 0.0);
    subtractColumns(tmp, mu, B + k, m, x, k);
    for (Int i = 0; i < mu; ++i) W[R[i]] += tmp[i];
  }
  for (Int j = 0; j < n; ++j) W[j] /= D[j];
  for (Int s = ns - 1; s >= 0; --s) {  // L' x = y
    const Int f = first[s], k = first[s + 1] - f, m = row_ptr[s + 1] - row_ptr[s], mu = m - k;
    const double* B = Lx + lx_ptr[s];
    double* x = W + f;
    const Int* R = rows + row_ptr[s] + k;
    if (k == 1) {  // one column: straight from place
      const double* b0 = B + 1;
      double dot = 0.0;
      for (Int i = 0; i < mu; ++i) dot += b0[i] * W[R[i]];
      x[0] -= dot;
      continue;
    }
    if (mu > 0) {
      for (Int i = 0; i < mu; ++i) tmp[i] = W[R[i]];
      transposedProduct(sums, mu, B + k, m, tmp, k);
      for (Int j = 0; j < k; ++j) x[j] -= sums[j];
    }
    for (Int j = k - 2; j >= 0; --j) {
      double dot = 0.0;
      transposedProduct(&dot, k - j - 1, B + static_cast<size_t>(j) * m + j + 1, m, x + j + 1, 1);
      x[j] -= dot;
    }
  }
  for (Int k = 0; k < n; ++k) RHS[perm[k]] = W[k] * S[k];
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
