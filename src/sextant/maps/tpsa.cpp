#include "sextant/maps/tpsa.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace sextant {
namespace tpsa {
namespace {
thread_local int current_order = 3;
}

Tables::Tables() {
  // Graded order, and within a degree lexicographic in the exponents (x first).
  int n = 0;
  for (int d = 0; d <= kMaxOrder; ++d) {
    std::vector<std::array<int, kVars>> deg;
    std::array<int, kVars> e{};
    // All exponent vectors with sum d, in descending lexicographic order.
    auto rec = [&](auto&& self, int var, int left) -> void {
      if (var == kVars - 1) {
        e[var] = left;
        deg.push_back(e);
        return;
      }
      for (int k = left; k >= 0; --k) {
        e[var] = k;
        self(self, var + 1, left - k);
      }
    };
    rec(rec, 0, d);
    for (const auto& m : deg) {
      for (int v = 0; v < kVars; ++v) exponent[n][v] = static_cast<uint8_t>(m[v]);
      degree[n] = static_cast<uint8_t>(d);
      norm_weight[n] = std::pow(kNormRadius, d);
      ++n;
    }
    size[d] = n;
  }
  for (int i = 0; i < kMaxSize; ++i)
    for (int j = 0; j < kMaxSize; ++j) {
      int e[kVars];
      for (int v = 0; v < kVars; ++v) e[v] = exponent[i][v] + exponent[j][v];
      product[i][j] = static_cast<int16_t>(index(e));
    }
  parent[0] = -1;
  for (int i = 1; i < kMaxSize; ++i) {
    int e[kVars];
    for (int v = 0; v < kVars; ++v) e[v] = exponent[i][v];
    int v = kVars - 1;
    while (e[v] == 0) --v;
    --e[v];
    parent[i] = static_cast<int16_t>(index(e));
    last_var[i] = static_cast<uint8_t>(v);
  }
}

int Tables::index(const int (&e)[kVars]) const {
  int d = 0;
  for (int v = 0; v < kVars; ++v) d += e[v];
  if (d > kMaxOrder) return -1;
  for (int i = d == 0 ? 0 : size[d - 1]; i < size[d]; ++i) {
    bool same = true;
    for (int v = 0; v < kVars && same; ++v) same = exponent[i][v] == e[v];
    if (same) return i;
  }
  return -1;
}

const Tables& tables() {
  static const Tables t;
  return t;
}

int order() { return current_order; }

OrderScope::OrderScope(int o) : previous_(current_order) {
  if (o < 1 || o > kMaxOrder)
    throw std::invalid_argument("map order " + std::to_string(o) + " outside 1.." + std::to_string(kMaxOrder));
  current_order = o;
}
OrderScope::~OrderScope() { current_order = previous_; }
}  // namespace tpsa

namespace {
/// Zeroes the coefficients [from, to).
void clear(Tps& a, int from, int to) {
  for (int i = from; i < to; ++i) a.c[i] = 0.0;
}
}  // namespace

Tps Tps::variable(int var, double at) {
  Tps r(at);
  const int n = tpsa::tables().size[1];
  clear(r, r.top, n);
  r.c[1 + var] = 1.0;
  r.top = n;
  return r;
}

double Tps::evaluate(const double (&dz)[tpsa::kVars]) const {
  const auto& t = tpsa::tables();
  std::array<double, tpsa::kMaxSize> m;
  m[0] = 1.0;
  double r = top > 0 ? c[0] : 0.0;
  for (int i = 1; i < top; ++i) {
    m[i] = m[t.parent[i]] * dz[t.last_var[i]];
    r += c[i] * m[i];
  }
  return r;
}

Tps& Tps::operator+=(const Tps& b) {
  if (b.top > top) {
    clear(*this, top, b.top);
    top = b.top;
  }
  for (int i = 0; i < b.top; ++i) c[i] += b.c[i];
  return *this;
}
Tps& Tps::operator-=(const Tps& b) {
  if (b.top > top) {
    clear(*this, top, b.top);
    top = b.top;
  }
  for (int i = 0; i < b.top; ++i) c[i] -= b.c[i];
  return *this;
}
Tps& Tps::operator+=(double b) {
  if (top == 0) {
    c[0] = 0.0;
    top = 1;
  }
  c[0] += b;
  return *this;
}
Tps& Tps::operator*=(double b) {
  for (int i = 0; i < top; ++i) c[i] *= b;
  return *this;
}

Tps operator*(const Tps& a, const Tps& b) {
  if (a.top <= 1) return b * a.constant();
  if (b.top <= 1) return a * b.constant();
  const auto& t = tpsa::tables();
  const int o = tpsa::order();
  const int n = t.size[o];
  Tps r;
  clear(r, 0, n);
  r.top = n;
  for (int i = 0; i < a.top; ++i) {
    const double ai = a.c[i];
    if (ai == 0.0) continue;
    const int d = t.degree[i];
    if (d > o) break;
    const int jm = std::min(b.top, t.size[o - d]);
    const int16_t* row = t.product[i];
    for (int j = 0; j < jm; ++j) r.c[row[j]] += ai * b.c[j];
  }
  return r;
}

namespace {
/// sum_n f[n] d^n for the nilpotent part d of a (d^(order+1) = 0), Horner's scheme.
Tps series(const Tps& a, const double* f) {
  const int o = tpsa::order();
  Tps d = a;
  if (d.top > 0) d.c[0] = 0.0;
  Tps r(f[o]);
  for (int k = o - 1; k >= 0; --k) r = r * d + f[k];
  return r;
}
}  // namespace

Tps vnorm(const Tps& a) {
  const auto& t = tpsa::tables();
  double m = 0.0;
  for (int i = 0; i < a.top; ++i) m = std::max(m, std::abs(a.c[i]) * t.norm_weight[i]);
  return Tps(m);
}

Tps inverse(const Tps& a) {
  const double a0 = a.constant();
  if (a0 == 0.0) throw tpsa::SeriesError("map mode: division by a series with zero constant part");
  if (a.top <= 1) return Tps(1.0 / a0);
  double f[tpsa::kMaxOrder + 1];
  double p = 1.0 / a0;
  for (int k = 0; k <= tpsa::order(); ++k) {  // d^k coefficient of 1/(a0 + d): (-1)^k a0^(-1-k)
    f[k] = (k % 2 == 0 ? p : -p);
    p /= a0;
  }
  return series(a, f);
}

Tps sqrt(const Tps& a) {
  const double a0 = a.constant();
  if (!(a0 > 0.0)) throw tpsa::SeriesError("map mode: square root of a series with constant part <= 0");
  const double s = std::sqrt(a0);
  if (a.top <= 1) return Tps(s);
  double f[tpsa::kMaxOrder + 1];
  double binom = 1.0, p = s;
  for (int k = 0; k <= tpsa::order(); ++k) {  // binom(1/2, k) a0^(1/2 - k)
    f[k] = binom * p;
    binom *= (0.5 - k) / (k + 1.0);
    p /= a0;
  }
  return series(a, f);
}
}  // namespace sextant
