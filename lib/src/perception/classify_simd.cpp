// SIMD classification pass (Section 2.3, Tables 1-2, eq. 1) with Highway: this file is
// compiled once per x86 target (foreach_target.h: SSSE3, SSE4, AVX2, AVX3 and the scalar
// baseline) and the Classifier picks the best one the CPU supports at construction. The
// dispatch is our own (CPUID via __builtin_cpu_supports, which also checks that the OS saves
// the AVX/AVX-512 state) rather than HWY_DYNAMIC_DISPATCH: that needs libhwy.so, whose load-time
// initialiser executes RDTSCP, which valgrind 3.19 cannot decode (SIGILL). The ops used here are
// header-only, so nothing links libhwy. Under valgrind (no AVX-512 in its CPUID) AVX2 runs.
// Structure of arrays, branch-free lanes, no allocation. Row by row: decode the raw row(s)
// into the depth row (LUT table windows, gather fallback; nearest-of-2x2 decimation; with
// PixelOutputs::kSummaryOnly into a one-row buffer, and no label stores), then
// classify that row while it is in L1; vectors outside every cylinder's per-row bound
// (compute_row_bounds, classify.cpp) skip the cylinder arithmetic. Summary-only from a raw
// frame, a vector whose columns or raw samples lie outside every bound is not decoded: its
// invalid pixels are counted from the raw samples (the valid ones form one raw interval). Per pixel: p = d *
// (ray_x[c], ray_y[r], 1); per cylinder one affine transform, radial^2 compares, the height band; obstacle
// lanes only (a vector with none skips the work) pay for sqrt, the table gather and the accumulation. Every
// float operation matches classify_pixel() (classify_kernel.hpp) in order, so labels and minima are
// bit-identical.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "classify_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
// foreach_target must come first.
#include <hwy/highway.h>

#include <algorithm>
#include <optional>

#include "classify_kernel.hpp"

HWY_BEFORE_NAMESPACE();
namespace proxguard::detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using DU = hn::RebindToUnsigned<DF>;

#if HWY_TARGET == HWY_SCALAR
// Baseline x86-64 without SSSE3: Highway's HWY_SCALAR lacks the u16 repartitions used below;
// the scalar reference is the same computation.
void ClassifyRows(const KernelArgs& a, FrameAccum& acc) noexcept { classify_scalar_rows(a, acc); }
#else
/// Decoder of raw Kinect/millimetre/TUM samples into gated metres, one float vector of output
/// columns at a time (the constants are set up once per frame).
class Decoder {
 public:
  explicit Decoder(const KernelArgs& a)
      : a_(a),
        n_(static_cast<int>(hn::Lanes(DF()))),
        in_w_(static_cast<std::size_t>(a.in_width)),
        inf_(hn::Set(DF(), kInvalidDepth)),
        vmin_(hn::Set(DF(), a.gate_min)),
        vmax_(hn::Set(DF(), a.gate_max)),
        vscale_(hn::Set(DF(), a.scale)),
        max_index_(hn::Set(DU(), static_cast<std::uint32_t>(KinectDepthLut::kSize - 1))),
        lo_mask_(hn::Set(DU(), 0xFFFFU)),
        windows_(a.kinect11 && a.lut_lo <= a.lut_hi),
        w_lo_(hn::Set(DI(), a.lut_lo - 1)),
        w_hi_(hn::Set(DI(), a.lut_hi + 1)),
        w_n_(hn::Set(DI(), n_)),
        w_mask_(hn::Set(DI(), n_ - 1)),
        w_minus1_(hn::Set(DI(), -1)) {}

  /// First raw sample row of output row r (the second is row0 + in_width when decimating).
  [[nodiscard]] const std::uint16_t* Row(int r) const {
    return a_.raw + static_cast<std::size_t>(a_.decimate ? 2 * r : r) * in_w_;
  }

  /// Output columns [c, c + N) of the row whose first raw sample row is `p0`.
  HWY_INLINE hn::Vec<DF> Vector(const std::uint16_t* HWY_RESTRICT p0, int c) const {
    const DU du;
    const DI di;
    const DF df;
    if (a_.decimate) {
      const hn::Repartition<std::uint16_t, DF> d16full;  // 2N lanes of u16
      const std::uint16_t* p1 = p0 + in_w_;
      // 2N samples as N u32 lanes: low half = even column, high half = odd column.
      const auto v0 = hn::BitCast(du, hn::LoadU(d16full, p0 + 2 * c));
      const auto v1 = hn::BitCast(du, hn::LoadU(d16full, p1 + 2 * c));
      const auto e0 = hn::And(v0, lo_mask_), o0 = hn::ShiftRight<16>(v0);
      const auto e1 = hn::And(v1, lo_mask_), o1 = hn::ShiftRight<16>(v1);
      if (windows_) {
        const int start = WindowStart(p0[2 * c]);
        const auto vbase = hn::Set(di, start);
        bool fits = true;
        const Window we0 = WindowIndex(e0, vbase, fits), wo0 = WindowIndex(o0, vbase, fits);
        const Window we1 = WindowIndex(e1, vbase, fits), wo1 = WindowIndex(o1, vbase, fits);
        if (fits) {
          const auto table = hn::LoadU(df, a_.lut_padded + kLutPad + start);
          const auto a0 = WindowLookup(table, we0), b0 = WindowLookup(table, wo0);
          const auto a1 = WindowLookup(table, we1), b1 = WindowLookup(table, wo1);
          return hn::Min(hn::Min(a0, b0), hn::Min(a1, b1));  // nearest wins
        }
      }
      const auto a0 = Decode(e0), b0 = Decode(o0);
      const auto a1 = Decode(e1), b1 = Decode(o1);
      return hn::Min(hn::Min(a0, b0), hn::Min(a1, b1));  // nearest wins
    }
    const hn::Rebind<std::uint16_t, DF> d16half;  // N lanes of u16
    const auto v = hn::PromoteTo(du, hn::LoadU(d16half, p0 + c));
    if (windows_) {
      const int start = WindowStart(p0[c]);
      bool fits = true;
      const Window w = WindowIndex(v, hn::Set(di, start), fits);
      if (fits) return WindowLookup(hn::LoadU(df, a_.lut_padded + kLutPad + start), w);
    }
    return Decode(v);
  }

 private:
  struct Window {
    hn::Vec<DI> idx;
    hn::Mask<DI> in_range;
  };
  HWY_INLINE hn::Vec<DF> Decode(hn::Vec<DU> v) const {
    const DF df;
    if (a_.kinect11) return hn::GatherIndex(df, a_.lut, hn::BitCast(DI(), hn::Min(v, max_index_)));
    const auto d = hn::Mul(hn::ConvertTo(df, hn::BitCast(DI(), v)), vscale_);
    return hn::IfThenElse(hn::And(hn::Ge(d, vmin_), hn::Le(d, vmax_)), d, inf_);
  }
  // Window lookup of the Kinect table (instead of a gather): neighbouring pixels have nearly
  // the same raw value, so the table entries a vector needs usually lie in the n entries
  // lut[base - n/2 .. base + n/2) around its first sample; one load and one in-register
  // permutation fetch them. Lanes outside the table's finite range [lut_lo, lut_hi] decode to
  // kInvalidDepth without the table (the table holds exactly that there). The result equals
  // lut[min(v, kSize - 1)] lane for lane; `fits` says whether every lane in range hit the
  // window. (Highway 1.0.3 has only < and > for integer lanes.)
  HWY_INLINE Window WindowIndex(hn::Vec<DU> v, hn::Vec<DI> vbase, bool& fits) const {
    const DI di;
    const auto vi = hn::BitCast(di, hn::Min(v, max_index_));
    const auto in_range = hn::And(hn::Gt(vi, w_lo_), hn::Lt(vi, w_hi_));
    const auto idx = hn::Sub(vi, vbase);
    const auto hit = hn::And(hn::Gt(idx, w_minus1_), hn::Lt(idx, w_n_));
    fits = fits && hn::AllTrue(di, hn::Or(hn::Not(in_range), hit));
    return Window{hn::And(idx, w_mask_), in_range};
  }
  HWY_INLINE hn::Vec<DF> WindowLookup(hn::Vec<DF> table, const Window& w) const {
    const DF df;
    const auto got = hn::TableLookupLanes(table, hn::IndicesFromVec(df, w.idx));
    return hn::IfThenElse(hn::RebindMask(df, w.in_range), got, inf_);
  }
  // Window start for a first sample `first` (clamped like the gather), as an index into the
  // padded table: [kLutPad + first - n/2, + n) lies inside it since kLutPad >= n/2.
  [[nodiscard]] int WindowStart(std::uint16_t first) const {
    const int f = first < KinectDepthLut::kSize ? first : KinectDepthLut::kSize - 1;
    return f - n_ / 2;
  }

  const KernelArgs& a_;
  int n_;
  std::size_t in_w_;
  hn::Vec<DF> inf_, vmin_, vmax_, vscale_;
  hn::Vec<DU> max_index_, lo_mask_;
  bool windows_;
  hn::Vec<DI> w_lo_, w_hi_, w_n_, w_mask_, w_minus1_;
};

/// Decode output columns [c_begin, c_end) of row r into out[c_begin, c_end) (vectors from
/// c_begin, the rest scalar).
void DecodeRow(const KernelArgs& a, const Decoder& dec, int r, float* HWY_RESTRICT out, int c_begin,
               int c_end) {
  const DF df;
  const int n = static_cast<int>(hn::Lanes(df));
  const std::uint16_t* p0 = dec.Row(r);
  int c = c_begin;
  for (; c + n <= c_end; c += n) hn::StoreU(dec.Vector(p0, c), df, out + c);
  for (; c < c_end; ++c) out[c] = decode_pixel(a, r, c);
}

/// Number of output pixels of row r in columns [c_begin, c_end) (multiples of the float
/// vector's lane count) whose depth decodes to kInvalidDepth, from the raw samples alone:
/// a sample is valid exactly when it lies in [a.raw_valid_lo, a.raw_valid_hi] (requires
/// a.raw_valid_lo <= a.raw_valid_hi), a decimated pixel when one of its 2x2 samples is.
std::size_t CountInvalidRaw(const KernelArgs& a, int r, int c_begin, int c_end) {
  const DF df;
  const hn::Repartition<std::uint16_t, DF> d16;  // 2N lanes of u16
  const hn::Rebind<std::uint16_t, DF> d16half;   // N lanes of u16
  const DU du;
  const int n = static_cast<int>(hn::Lanes(df));
  const auto in_w = static_cast<std::size_t>(a.in_width);
  const auto lo = hn::Set(d16, static_cast<std::uint16_t>(a.raw_valid_lo));
  const auto span = hn::Set(d16, static_cast<std::uint16_t>(a.raw_valid_hi - a.raw_valid_lo));
  const auto one = hn::Set(d16, static_cast<std::uint16_t>(1));
  // 1 where the sample is outside [lo, hi] (v - lo wraps below lo), else 0.
  const auto invalid = [&](hn::Vec<decltype(d16)> v) {
    return hn::Min(hn::SaturatedSub(hn::Sub(v, lo), span), one);
  };
  const auto lo16 = hn::Set(du, 0xFFFFU);
  int c = c_begin;
  std::size_t count = 0;
  if (a.decimate) {
    // 2N samples of each of the two rows = N output columns; u32 lane l holds columns 2l, 2l+1.
    const std::uint16_t* p0 = a.raw + static_cast<std::size_t>(2 * r) * in_w;
    const std::uint16_t* p1 = p0 + in_w;
    auto acc = hn::Zero(du);
    for (; c + n <= c_end; c += n) {
      const auto both =
          hn::BitCast(du, hn::And(invalid(hn::LoadU(d16, p0 + 2 * c)), invalid(hn::LoadU(d16, p1 + 2 * c))));
      acc = hn::Add(acc, hn::And(both, hn::ShiftRight<16>(both)));  // all four samples invalid
    }
    count = static_cast<std::size_t>(hn::GetLane(hn::SumOfLanes(du, hn::And(acc, lo16))));
  } else {
    const std::uint16_t* p = a.raw + static_cast<std::size_t>(r) * in_w;
    auto acc = hn::Zero(d16);  // at most width / 2N per lane
    for (; c + 2 * n <= c_end; c += 2 * n) acc = hn::Add(acc, invalid(hn::LoadU(d16, p + c)));
    const auto acc32 = hn::BitCast(du, acc);
    count = static_cast<std::size_t>(
        hn::GetLane(hn::SumOfLanes(du, hn::Add(hn::And(acc32, lo16), hn::ShiftRight<16>(acc32)))));
    if (c < c_end) {  // one half vector (c_end - c == N)
      const auto v = hn::LoadU(d16half, p + c);
      const auto bad = hn::Min(
          hn::SaturatedSub(hn::Sub(v, hn::Set(d16half, static_cast<std::uint16_t>(a.raw_valid_lo))),
                           hn::Set(d16half, static_cast<std::uint16_t>(a.raw_valid_hi - a.raw_valid_lo))),
          hn::Set(d16half, static_cast<std::uint16_t>(1)));
      count += static_cast<std::size_t>(hn::GetLane(hn::SumOfLanes(du, hn::PromoteTo(du, bad))));
    }
  }
  return count;
}

/// End of a row, one cylinder: adds the row's float sums of its obstacle lanes (reduced into
/// double), its obstacle count and its per-lane minima (`depth` is the row's depth, `row_off`
/// its first pixel index) to the frame accumulator; `min_depth` (when set) holds each lane's
/// depth of its minimum instead (the hidden candidates' depths, Occlusion::kConservative).
HWY_INLINE void AddRowSums(CylinderAccum& ca, std::size_t obstacles, hn::Vec<DF> area, hn::Vec<DF> f,
                           hn::Vec<DF> dx, hn::Vec<DF> dy, hn::Vec<DF> px, hn::Vec<DF> py, hn::Vec<DF> pz,
                           hn::Vec<DF> min_s, hn::Vec<DI> min_index, const float* HWY_RESTRICT depth,
                           std::size_t row_off, const float* HWY_RESTRICT min_depth = nullptr) {
  const DF df;
  const DI di;
  const int n = static_cast<int>(hn::Lanes(df));
  ca.obstacle += static_cast<std::int64_t>(obstacles);
  const auto sum = [&](hn::Vec<DF> v) { return static_cast<double>(hn::GetLane(hn::SumOfLanes(df, v))); };
  ca.area += sum(area);
  ca.fsum += sum(f);
  ca.fdx += sum(dx);
  ca.fdy += sum(dy);
  ca.fpx += sum(px);
  ca.fpy += sum(py);
  ca.fpz += sum(pz);
  HWY_ALIGN float mins[hn::MaxLanes(df)];
  HWY_ALIGN std::int32_t imins[hn::MaxLanes(df)];
  hn::Store(min_s, df, mins);
  hn::Store(min_index, di, imins);
  // Rows arrive in order, lanes hold their first minimum: the smallest index wins ties. The
  // lanes' minima lie in this row (the accumulators are per row), still in `depth`.
  for (int l = 0; l < n; ++l) {
    if (imins[l] < 0) continue;
    if (mins[l] < ca.min_s || (mins[l] == ca.min_s && imins[l] < ca.min_index)) {
      ca.min_s = mins[l];
      ca.min_index = imins[l];
      ca.min_depth =
          min_depth != nullptr ? min_depth[l] : depth[static_cast<std::size_t>(imins[l]) - row_off];
    }
  }
}

/// K cylinders; kRawCull: summary-only from a raw frame whose valid samples form one interval
/// (a separate instantiation, so the stored pass's loop carries none of its state); kOcc:
/// Occlusion::kConservative (union semantics), each cylinder tests the pixels' hidden
/// candidates (hidden_candidate(), classify_kernel.hpp) with the same operations.
template <int K, bool kRawCull, bool kOcc>
void ClassifyRowsK(const KernelArgs& a, FrameAccum& acc) {
  const DF df;
  const DI di;
  const hn::Rebind<std::uint8_t, DI> d8;
  const int n = static_cast<int>(hn::Lanes(df));
  const auto zero = hn::Zero(df);
  const auto one = hn::Set(df, 1.0F);
  const auto inf = hn::Set(df, kInvalidDepth);
  const auto inv_ff = hn::Set(df, a.inv_ff);
  const auto inv_step = hn::Set(df, a.table->inv_step);
  const auto last_sample = hn::Set(df, static_cast<float>(ForceTable::kSamples - 1));
  const auto occ_depth = hn::Set(df, a.occ_depth);
  const auto min_radial = hn::Set(df, kMinRadial);
#if HWY_TARGET == HWY_AVX2 || HWY_TARGET == HWY_AVX3
  const std::int64_t* HWY_RESTRICT pairs = a.force_pairs;
#else
  const float* table0 = a.table->value.data();
  const float* table1 = table0 + 1;
#endif
  const auto i0 = hn::Set(di, 0), i1 = hn::Set(di, 1), i2 = hn::Set(di, 2), i3 = hn::Set(di, 3);
  const auto i255 = hn::Set(di, kNoCylinder);
  const auto i254 = hn::Set(di, kBodyCapsule);
  const int num_body = a.num_body;
  const auto lane = hn::Iota(di, 0);
  // Everything the inner loop reads is copied into locals first: the label stores go through
  // uint8_t*, which may alias anything, so values read through `a` would be reloaded (and
  // re-broadcast) after every store.
  const int width = a.width;
  const float* HWY_RESTRICT col_x = a.col_x;
  std::uint8_t* HWY_RESTRICT labels_out = a.labels;
  std::uint8_t* HWY_RESTRICT deciding_out = a.deciding;
  const bool paper = a.paper;
  const bool store = a.store_pixels;  // PixelOutputs::kStore
  // Summary-only from a raw frame: pixels outside every bound are not decoded.
  constexpr bool raw_count = kRawCull;
  const DU du;
  const hn::Rebind<std::uint16_t, DF> d16h;       // N lanes of u16
  const hn::Repartition<std::uint16_t, DF> d16f;  // 2N lanes of u16
  const auto zero16h = hn::Zero(d16h);
  const auto zero16f = hn::Zero(d16f);
  const auto one16h = hn::Set(d16h, static_cast<std::uint16_t>(1));
  const auto one16f = hn::Set(d16f, static_cast<std::uint16_t>(1));
  const auto valid_lo = hn::Set(d16h, static_cast<std::uint16_t>(a.raw_valid_lo));
  const auto valid_span = hn::Set(d16h, static_cast<std::uint16_t>(a.raw_valid_hi - a.raw_valid_lo));
  const auto valid_lo2 = hn::Set(d16f, static_cast<std::uint16_t>(a.raw_valid_lo));
  const auto valid_span2 = hn::Set(d16f, static_cast<std::uint16_t>(a.raw_valid_hi - a.raw_valid_lo));
  std::optional<Decoder> decoder;
  if (a.raw != nullptr) decoder.emplace(a);
  hn::Vec<DF> cm[K][12], c_height[K], c_radius2[K], c_range2[K], c_radius[K];
  for (int k = 0; k < K; ++k) {
    const CylinderKernel& ck = a.cyl[static_cast<std::size_t>(k)];
    for (int j = 0; j < 12; ++j) cm[k][j] = hn::Set(df, ck.m[static_cast<std::size_t>(j)]);
    c_height[k] = hn::Set(df, ck.height_m);
    c_radius2[k] = hn::Set(df, ck.radius2);
    c_range2[k] = hn::Set(df, ck.range2);
    c_radius[k] = hn::Set(df, ck.radius_m);
  }

  for (int r = 0; r < a.height; ++r) {
    const std::size_t row_off = static_cast<std::size_t>(r) * static_cast<std::size_t>(a.width);
    // kSummaryOnly decodes into the one-row buffer, which stays in L1.
    float* HWY_RESTRICT depth = (a.raw != nullptr && !store) ? a.row_depth : a.depth + row_off;
    const auto vry = hn::Set(df, a.row_y[r]);
    // Per-row float accumulators, reduced into double at the end of the row.
    hn::Vec<DF> s_area[K], s_f[K], s_dx[K], s_dy[K], s_px[K], s_py[K], s_pz[K], s_min[K];
    hn::Vec<DI> s_imin[K];
    hn::Vec<DF> s_dmin[K];  // kOcc: the depth of each lane's minimum (its hidden candidate's)
    bool row_any[K];
    std::size_t n_cyl_hidden[K] = {};
    for (int k = 0; k < K; ++k) {
      s_area[k] = s_f[k] = s_dx[k] = s_dy[k] = s_px[k] = s_py[k] = s_pz[k] = zero;
      s_min[k] = s_dmin[k] = inf;
      s_imin[k] = hn::Set(di, -1);
      row_any[k] = false;
    }
    std::size_t n_manip = 0, n_obst = 0, n_invalid = 0;
    [[maybe_unused]] std::size_t n_hidden = 0;  // kOcc
    std::size_t n_self = 0;                     // manipulator lanes of the self-filter alone (no cylinder)
    std::size_t n_cyl_manip[K] = {};
    std::size_t n_cyl_obst[K] = {};
    // This row's bounds of the sensing volumes (compute_row_bounds, classify.cpp).
    const RowBound* rb = a.bounds + static_cast<std::size_t>(r) * kMaxCylinders;
    hn::Vec<DF> b_lo[K], b_hi[K];
    int b_c0[K], b_c1[K];
    int u_c0 = width, u_c1 = -1;  // the union of the column intervals (empty: u_c0 > u_c1)
    for (int k = 0; k < K; ++k) {
      b_lo[k] = hn::Set(df, rb[k].z_lo_m);
      b_hi[k] = hn::Set(df, rb[k].z_hi_m);
      b_c0[k] = rb[k].c0;
      b_c1[k] = rb[k].c1;
      if (rb[k].c0 <= rb[k].c1) {
        u_c0 = std::min(u_c0, rb[k].c0);
        u_c1 = std::max(u_c1, rb[k].c1);
      }
    }
    // This row's body capsules with a non-empty bound (the self-filter), compacted.
    const RowBound* bb =
        num_body > 0 ? a.body_bounds + static_cast<std::size_t>(r) * kMaxBodyCapsules : nullptr;
    int nb = 0;
    int ub_c0 = width, ub_c1 = -1;  // the union of the bodies' column intervals
    int bj[kMaxBodyCapsules];
    int bb_c0[kMaxBodyCapsules], bb_c1[kMaxBodyCapsules];
    hn::Vec<DF> bb_lo[kMaxBodyCapsules], bb_hi[kMaxBodyCapsules];
    for (int j = 0; j < num_body; ++j) {
      if (bb[j].c0 > bb[j].c1) continue;
      bj[nb] = j;
      bb_c0[nb] = bb[j].c0;
      bb_c1[nb] = bb[j].c1;
      bb_lo[nb] = hn::Set(df, bb[j].z_lo_m);
      bb_hi[nb] = hn::Set(df, bb[j].z_hi_m);
      ++nb;
      ub_c0 = std::min(ub_c0, bb[j].c0);
      ub_c1 = std::max(ub_c1, bb[j].c1);
    }
    if (nb > 0) {
      u_c0 = std::min(u_c0, ub_c0);
      u_c1 = std::max(u_c1, ub_c1);
    }
    // The vectors [c_lo, c_hi) meet the union of the column intervals; the loop below labels
    // the others ignored/invalid from their depth alone. Summary-only from a raw frame, only
    // [c_lo, c_hi) (and the scalar row tail) is decoded, and the invalid pixels of the other
    // vectors are counted from the raw samples.
    const int c_vec = width - width % n;  // end of the vectors; the rest is the scalar tail
    int c_lo = 0, c_hi = 0;
    if (u_c0 <= u_c1) {
      c_lo = std::min(c_vec, u_c0 - u_c0 % n);
      c_hi = std::min(c_vec, u_c1 - u_c1 % n + n);
    }
    int c = 0;
    const std::uint16_t* HWY_RESTRICT raw0 = nullptr;  // this row's first raw sample row
    if (a.raw != nullptr) raw0 = decoder->Row(r);
    const std::uint16_t* HWY_RESTRICT raw1 = raw0 != nullptr && a.decimate ? raw0 + a.in_width : raw0;
    // The raw samples that can decode into some cylinder's depth interval of this row (the
    // union of the intervals; Kinect and millimetre decodes are monotonic).
    int ru_lo = 65535, ru_hi = 0;
    if (raw_count) {
      for (int k = 0; k < K; ++k) {
        if (rb[k].c0 > rb[k].c1 || rb[k].raw_lo > rb[k].raw_hi) continue;
        ru_lo = std::min(ru_lo, rb[k].raw_lo);
        ru_hi = std::max(ru_hi, rb[k].raw_hi);
      }
      for (int i = 0; i < nb; ++i) {
        const RowBound& q = bb[bj[i]];
        if (q.raw_lo > q.raw_hi) continue;
        ru_lo = std::min(ru_lo, q.raw_lo);
        ru_hi = std::max(ru_hi, q.raw_hi);
      }
      if (ru_lo > ru_hi) c_lo = c_hi = 0;  // no sample of the row can be claimed
      n_invalid += CountInvalidRaw(a, r, 0, c_lo) + CountInvalidRaw(a, r, c_hi, c_vec);
      DecodeRow(a, *decoder, r, depth, c_vec, width);  // the scalar tail
      c = c_lo;
    } else if (a.raw != nullptr) {
      DecodeRow(a, *decoder, r, depth, 0, width);
    }
    const auto vru_lo = hn::Set(d16h, static_cast<std::uint16_t>(ru_lo));
    const auto vru_span = hn::Set(d16h, static_cast<std::uint16_t>(ru_hi - ru_lo));
    const auto vru_lo2 = hn::Set(d16f, static_cast<std::uint16_t>(ru_lo));
    const auto vru_span2 = hn::Set(d16f, static_cast<std::uint16_t>(ru_hi - ru_lo));
    auto inv_h = hn::Zero(d16h);  // invalid pixels of raw-culled vectors (1 a lane each)
    auto inv_u = hn::Zero(du);    // the same when decimating
    const int c_loop_end = raw_count ? c_hi : c_vec;
    for (; c < c_loop_end; c += n) {
      hn::Vec<DF> d;
      if (raw_count) {
        // Raw early-out: no sample of the vector decodes into a cylinder's depth interval of
        // this row, so no lane can be claimed; count its invalid pixels from the samples.
        if (a.decimate) {
          const auto v0 = hn::LoadU(d16f, raw0 + 2 * c);
          const auto v1 = hn::LoadU(d16f, raw1 + 2 * c);
          const auto t = hn::Min(hn::SaturatedSub(hn::Sub(v0, vru_lo2), vru_span2),
                                 hn::SaturatedSub(hn::Sub(v1, vru_lo2), vru_span2));
          if (hn::AllFalse(d16f, hn::Eq(t, zero16f))) {
            const auto both = hn::BitCast(
                du, hn::And(hn::Min(hn::SaturatedSub(hn::Sub(v0, valid_lo2), valid_span2), one16f),
                            hn::Min(hn::SaturatedSub(hn::Sub(v1, valid_lo2), valid_span2), one16f)));
            inv_u = hn::Add(inv_u, hn::And(both, hn::ShiftRight<16>(both)));
            continue;
          }
        } else {
          const auto v = hn::LoadU(d16h, raw0 + c);
          if (hn::AllFalse(d16h, hn::Eq(hn::SaturatedSub(hn::Sub(v, vru_lo), vru_span), zero16h))) {
            inv_h = hn::Add(inv_h, hn::Min(hn::SaturatedSub(hn::Sub(v, valid_lo), valid_span), one16h));
            continue;
          }
        }
        d = decoder->Vector(raw0, c);
        hn::StoreU(d, df, depth + c);  // AddRowSums reads the depth of the row's minima
      } else {
        d = hn::LoadU(df, depth + c);
      }
      const auto valid = hn::Lt(d, inf);
      // Every lane ignored or invalid: no label composition, no counts beyond invalid.
      const auto store_plain = [&]() {
        n_invalid += static_cast<std::size_t>(n) - hn::CountTrue(df, valid);
        if (!store) return;
        const auto label = hn::IfThenElse(hn::RebindMask(di, valid), i0, i3);
        hn::StoreU(hn::DemoteTo(d8, label), d8, labels_out + row_off + static_cast<std::size_t>(c));
        hn::StoreU(hn::DemoteTo(d8, i255), d8, deciding_out + row_off + static_cast<std::size_t>(c));
      };
      // Early-out: cylinder k can only claim a lane whose depth and column lie within its row
      // bound (conservative), so a vector outside every bound is ignored/invalid. Columns
      // outside the union of the intervals need no per-cylinder test.
      if (c + n <= u_c0 || c > u_c1) {
        store_plain();
        continue;
      }
      bool need[K];
      bool need_any = false;
      for (int k = 0; k < K; ++k) {
        need[k] = c + n > b_c0[k] && c <= b_c1[k] &&
                  !hn::AllFalse(df, hn::And(hn::Ge(d, b_lo[k]), hn::Le(d, b_hi[k])));
        need_any = need_any || need[k];
      }
      bool bneed[kMaxBodyCapsules];
      bool need_body = false;
      const int nb_vec = c + n > ub_c0 && c <= ub_c1 ? nb : 0;  // outside every body's columns: none
      for (int i = 0; i < nb_vec; ++i) {
        bneed[i] = c + n > bb_c0[i] && c <= bb_c1[i] &&
                   !hn::AllFalse(df, hn::And(hn::Ge(d, bb_lo[i]), hn::Le(d, bb_hi[i])));
        need_body = need_body || bneed[i];
      }
      if (!need_any && !need_body) {
        store_plain();
        continue;
      }
      const auto rx = hn::LoadU(df, col_x + c);
      const auto x = hn::Mul(d, rx);
      const auto y = hn::Mul(d, vry);
      const auto z = d;
      hn::Vec<DF> px[K], py[K], pz[K], r2[K];
      hn::Mask<DF> band[K], inside[K], near[K];
      [[maybe_unused]] hn::Vec<DF> qd[K];                // kOcc: the candidates' depths
      [[maybe_unused]] hn::Mask<DF> near_seen[K];        // kOcc: the measured points' `near`
      [[maybe_unused]] hn::Vec<DF> sx[K], sy[K], sz[K];  // kOcc: the measured points (centroid)
      for (int k = 0; k < K; ++k) {
        if (!paper && !need[k]) {
          // Union semantics use only `inside` and `near` of cylinder k, both false in every
          // lane outside its bound. (Table 2's relabelling also uses the band: not skipped.)
          px[k] = py[k] = pz[k] = r2[k] = zero;
          band[k] = inside[k] = near[k] = hn::FirstN(df, 0);
          if constexpr (kOcc) {
            qd[k] = sx[k] = sy[k] = sz[k] = zero;
            near_seen[k] = near[k];
          }
          continue;
        }
        const hn::Vec<DF>* m = cm[k];
        // Section 2.3: into the body frame of cylinder k (same operation order as the scalar).
        px[k] = hn::Add(hn::Add(hn::Add(hn::Mul(m[0], x), hn::Mul(m[1], y)), hn::Mul(m[2], z)), m[3]);
        py[k] = hn::Add(hn::Add(hn::Add(hn::Mul(m[4], x), hn::Mul(m[5], y)), hn::Mul(m[6], z)), m[7]);
        pz[k] = hn::Add(hn::Add(hn::Add(hn::Mul(m[8], x), hn::Mul(m[9], y)), hn::Mul(m[10], z)), m[11]);
        r2[k] = hn::Add(hn::Mul(px[k], px[k]), hn::Mul(py[k], py[k]));
        band[k] = hn::And(valid, hn::And(hn::Gt(pz[k], zero), hn::Lt(pz[k], c_height[k])));  // Table 1 l.5
        inside[k] = hn::And(band[k], hn::Lt(r2[k], c_radius2[k]));                           // l.7
        near[k] = hn::AndNot(inside[k], hn::And(band[k], hn::Lt(r2[k], c_range2[k])));       // l.9
        if constexpr (kOcc) {
          // hidden_candidate(): a candidate in the sensing volume replaces the measured point
          // for the force and the distance; `inside` stays the measured point's.
          near_seen[k] = near[k];
          sx[k] = px[k];
          sy[k] = py[k];
          sz[k] = pz[k];
          const auto mx = hn::Add(hn::Add(hn::Mul(m[0], rx), hn::Mul(m[1], vry)), m[2]);
          const auto my = hn::Add(hn::Add(hn::Mul(m[4], rx), hn::Mul(m[5], vry)), m[6]);
          const auto mz = hn::Add(hn::Add(hn::Mul(m[8], rx), hn::Mul(m[9], vry)), m[10]);
          const auto qa = hn::Add(hn::Mul(mx, mx), hn::Mul(my, my));
          const auto ts = hn::Div(hn::Neg(hn::Add(hn::Mul(mx, m[3]), hn::Mul(my, m[7]))), qa);
          auto tc = hn::IfThenElse(hn::Gt(ts, d), ts, d);
          const auto t_max = hn::Add(d, occ_depth);
          tc = hn::IfThenElse(hn::Lt(tc, t_max), tc, t_max);
          auto dt = hn::Sub(tc, d);
          auto qx = hn::Add(px[k], hn::Mul(dt, mx));
          auto qy = hn::Add(py[k], hn::Mul(dt, my));
          auto q2 = hn::Add(hn::Mul(qx, qx), hn::Mul(qy, qy));
          const auto enters = hn::Lt(q2, c_radius2[k]);
          if (!hn::AllFalse(df, enters)) {
            // The segment enters the cylinder: its entry point (hidden_candidate()).
            const auto qb = hn::Add(hn::Mul(px[k], mx), hn::Mul(py[k], my));
            const auto qc = hn::Sub(r2[k], c_radius2[k]);
            const auto disc = hn::Sub(hn::Mul(qb, qb), hn::Mul(qa, qc));
            auto e =
                hn::Div(hn::Sub(hn::Neg(qb), hn::Sqrt(hn::IfThenElse(hn::Gt(disc, zero), disc, zero))), qa);
            e = hn::IfThenElse(hn::Gt(e, zero), e, zero);
            dt = hn::IfThenElse(enters, e, dt);
            tc = hn::IfThenElse(enters, hn::Add(d, e), tc);
            qx = hn::IfThenElse(enters, hn::Add(px[k], hn::Mul(e, mx)), qx);
            qy = hn::IfThenElse(enters, hn::Add(py[k], hn::Mul(e, my)), qy);
            q2 = hn::IfThenElse(enters, hn::Add(hn::Mul(qx, qx), hn::Mul(qy, qy)), q2);
          }
          const auto qz = hn::Add(pz[k], hn::Mul(dt, mz));
          const auto near_c = hn::And(hn::And(valid, hn::And(hn::Gt(qz, zero), hn::Lt(qz, c_height[k]))),
                                      hn::Lt(q2, c_range2[k]));
          // Else a measured point in the sensing volume stays what pushes.
          qd[k] = hn::IfThenElse(near_c, tc, d);
          px[k] = hn::IfThenElse(near_c, qx, px[k]);
          py[k] = hn::IfThenElse(near_c, qy, py[k]);
          pz[k] = hn::IfThenElse(near_c, qz, pz[k]);
          r2[k] = hn::IfThenElse(near_c, q2, r2[k]);
          near[k] = hn::Or(near_c, near[k]);
        }
      }
      // Self-filter: lanes inside a padded body capsule (the same operations as inside_body()).
      // Only lanes no cylinder contains can change (in both semantics a lane inside some
      // cylinder is manipulator), so a vector without such a lane skips the test.
      auto body = hn::FirstN(df, 0);
      auto candidate = valid;
      for (int k = 0; k < K; ++k) candidate = hn::AndNot(inside[k], candidate);
      if (need_body && !hn::AllFalse(df, candidate)) {
        for (int i = 0; i < nb_vec; ++i) {
          if (!bneed[i]) continue;
          const BodyKernel& bk = a.body[static_cast<std::size_t>(bj[i])];
          const float* m = bk.m.data();
          const auto bx =
              hn::Add(hn::Add(hn::Add(hn::Mul(hn::Set(df, m[0]), x), hn::Mul(hn::Set(df, m[1]), y)),
                              hn::Mul(hn::Set(df, m[2]), z)),
                      hn::Set(df, m[3]));
          const auto by =
              hn::Add(hn::Add(hn::Add(hn::Mul(hn::Set(df, m[4]), x), hn::Mul(hn::Set(df, m[5]), y)),
                              hn::Mul(hn::Set(df, m[6]), z)),
                      hn::Set(df, m[7]));
          const auto bz =
              hn::Add(hn::Add(hn::Add(hn::Mul(hn::Set(df, m[8]), x), hn::Mul(hn::Set(df, m[9]), y)),
                              hn::Mul(hn::Set(df, m[10]), z)),
                      hn::Set(df, m[11]));
          const auto e = hn::Max(hn::Max(hn::Neg(bz), hn::Sub(bz, hn::Set(df, bk.length_m))), zero);
          const auto d2 = hn::Add(hn::Add(hn::Mul(bx, bx), hn::Mul(by, by)), hn::Mul(e, e));
          body = hn::Or(body, hn::Lt(d2, hn::Set(df, bk.radius2)));
        }
        body = hn::And(body, candidate);
      }
      {
        // No lane inside a cylinder, its sensing volume or a body capsule: ignored/invalid under
        // both semantics (a 'paper' relabelling by a band without SR also yields ignored, cylinder 255).
        auto any = hn::Or(body, hn::Or(inside[0], near[0]));
        for (int k = 1; k < K; ++k) any = hn::Or(any, hn::Or(inside[k], near[k]));
        if (hn::AllFalse(df, any)) {
          store_plain();
          continue;
        }
      }
      const auto kidx = [&](int k) { return k == 0 ? i0 : k == 1 ? i1 : k == 2 ? i2 : i3; };
      hn::Vec<DI> label = i0, decider = i255;  // composed under `paper` or when stored
      hn::Mask<DF> obst;
      if (paper) {
        // Table 2: Table 1 with each cylinder in turn.
        label = hn::IfThenElse(hn::RebindMask(di, valid), i0, i3);
        decider = i255;
        for (int k = 0; k < K; ++k) {
          const auto in_k = hn::RebindMask(di, inside[k]);
          const auto near_k = hn::RebindMask(di, near[k]);
          const auto touch =
              hn::And(hn::RebindMask(di, band[k]), hn::Or(hn::Eq(label, i0), hn::Eq(label, i2)));  // l.3, l.5
          const auto new_label = hn::IfThenElse(in_k, i1, hn::IfThenElseZero(near_k, i2));
          const auto new_decider = hn::IfThenElse(hn::Or(in_k, near_k), kidx(k), i255);
          label = hn::IfThenElse(touch, new_label, label);
          decider = hn::IfThenElse(touch, new_decider, decider);
        }
        // Self-filter: body lanes the cylinders did not make manipulator.
        const auto self = hn::AndNot(hn::Eq(label, i1), hn::RebindMask(di, body));
        n_self += hn::CountTrue(di, self);
        label = hn::IfThenElse(self, i1, label);
        decider = hn::IfThenElse(self, i254, decider);
        obst = hn::RebindMask(df, hn::Eq(label, i2));
        n_manip += hn::CountTrue(di, hn::Eq(label, i1));
      } else {
        auto manip = inside[0];
        auto near_any = near[0];
        for (int k = 1; k < K; ++k) {
          manip = hn::Or(manip, inside[k]);
          near_any = hn::Or(near_any, near[k]);
        }
        const auto self = hn::AndNot(manip, body);  // the self-filter's own manipulator lanes
        obst = hn::AndNot(hn::Or(manip, body), near_any);
        n_manip += hn::CountTrue(df, manip);
        if (need_body) {
          const std::size_t ns = hn::CountTrue(df, self);
          n_manip += ns;
          n_self += ns;
        }
        // A manipulator lane's deciding cylinder is the lowest-index one containing it: count
        // the lanes each cylinder claims first (no labels needed).
        if (K > 1) {
          auto claimed = inside[0];
          n_cyl_manip[0] += hn::CountTrue(df, inside[0]);
          for (int k = 1; k < K; ++k) {
            n_cyl_manip[k] += hn::CountTrue(df, hn::AndNot(claimed, inside[k]));
            claimed = hn::Or(claimed, inside[k]);
          }
        }
        if (store) {
          auto dec_m = i255;
          auto dec_o = i255;
          for (int k = K - 1; k >= 0; --k) {
            dec_m = hn::IfThenElse(hn::RebindMask(di, inside[k]), kidx(k), dec_m);
            dec_o = hn::IfThenElse(hn::RebindMask(di, near[k]), kidx(k), dec_o);
          }
          const auto manip_i = hn::RebindMask(di, manip);
          const auto obst_i = hn::RebindMask(di, obst);
          const auto self_i = hn::RebindMask(di, self);
          decider = hn::IfThenElse(manip_i, dec_m,
                                   hn::IfThenElse(self_i, i254, hn::IfThenElse(obst_i, dec_o, i255)));
          label =
              hn::IfThenElse(hn::RebindMask(di, valid),
                             hn::IfThenElse(hn::Or(manip_i, self_i), i1, hn::IfThenElseZero(obst_i, i2)), i3);
        }
      }
      n_invalid += static_cast<std::size_t>(n) - hn::CountTrue(df, valid);
      if (store) {
        hn::StoreU(hn::DemoteTo(d8, label), d8, labels_out + row_off + static_cast<std::size_t>(c));
        hn::StoreU(hn::DemoteTo(d8, decider), d8, deciding_out + row_off + static_cast<std::size_t>(c));
      }
      if (K == 1) {
        n_cyl_manip[0] = n_manip - n_self;
      } else if (paper) {  // (union: counted above from the masks)
        const auto is_m = hn::Eq(label, i1);
        for (int k = 0; k < K; ++k)
          n_cyl_manip[k] += hn::CountTrue(di, hn::And(is_m, hn::Eq(decider, kidx(k))));
      }
      if (hn::AllFalse(df, obst)) continue;
      n_obst += hn::CountTrue(df, obst);
      if constexpr (kOcc) {
        auto seen = near_seen[0];
        for (int k = 1; k < K; ++k) seen = hn::Or(seen, near_seen[k]);
        n_hidden += hn::CountTrue(df, hn::AndNot(seen, obst));
      }
      const auto area = hn::Mul(hn::Mul(d, d), inv_ff);
      const auto index = hn::Add(lane, hn::Set(di, static_cast<std::int32_t>(row_off) + c));
      for (int k = 0; k < K; ++k) {
        const auto obst_k =
            hn::And(obst, near[k]);  // not `cm`: that shadowed the cm[K][12] array (clang -Wshadow)
        if (hn::AllFalse(df, obst_k)) continue;
        row_any[k] = true;
        n_cyl_obst[k] += hn::CountTrue(df, obst_k);
        hn::Vec<DF> area_k = area;
        if constexpr (kOcc) {
          area_k = hn::Mul(hn::Mul(qd[k], qd[k]), inv_ff);
          n_cyl_hidden[k] += hn::CountTrue(df, hn::AndNot(near_seen[k], obst_k));
        }
        const auto radial = hn::Sqrt(r2[k]);
        auto s = hn::Sub(radial, c_radius[k]);
        if constexpr (kOcc) s = hn::IfThenElse(hn::Gt(s, zero), s, zero);  // reaches the arm: 0
        // ForceTable::lookup, lane-wise (eq. 1 tabulated): clamp below, 0 past the range.
        auto xs = hn::Mul(s, inv_step);
        xs = hn::IfThenElse(hn::Lt(xs, zero), zero, xs);
        const auto in_range = hn::And(obst_k, hn::Lt(xs, last_sample));
        xs = hn::IfThenElseZero(in_range, xs);
        const auto idx = hn::ConvertTo(di, xs);
        const auto t = hn::Sub(xs, hn::ConvertTo(df, idx));
#if HWY_TARGET == HWY_AVX2 || HWY_TARGET == HWY_AVX3
        // value[i] and value[i + 1] with one 64-bit gather per half vector (half the elements
        // of two 32-bit gathers): pairs[i] holds both floats, low word = value[i].
        const hn::Repartition<std::int64_t, DF> d64;
        const hn::Half<DI> dih;
        const auto g_lo =
            hn::BitCast(df, hn::GatherIndex(d64, pairs, hn::PromoteTo(d64, hn::LowerHalf(dih, idx))));
        const auto g_hi =
            hn::BitCast(df, hn::GatherIndex(d64, pairs, hn::PromoteTo(d64, hn::UpperHalf(dih, idx))));
        const auto v0 = hn::ConcatEven(df, g_hi, g_lo);
        const auto v1 = hn::ConcatOdd(df, g_hi, g_lo);
#else
        const auto v0 = hn::GatherIndex(df, table0, idx);
        const auto v1 = hn::GatherIndex(df, table1, idx);
#endif
        const auto fv = hn::IfThenElseZero(in_range, hn::Add(hn::Mul(v0, hn::Sub(one, t)), hn::Mul(v1, t)));
        const auto f = hn::Mul(area_k, fv);
        const auto g =
            hn::Div(f, kOcc ? hn::IfThenElse(hn::Lt(radial, min_radial), min_radial, radial) : radial);
        s_area[k] = hn::Add(s_area[k], hn::IfThenElseZero(obst_k, area_k));
        s_f[k] = hn::Add(s_f[k], hn::IfThenElseZero(obst_k, f));
        s_dx[k] = hn::Add(s_dx[k], hn::IfThenElseZero(obst_k, hn::Mul(g, px[k])));
        s_dy[k] = hn::Add(s_dy[k], hn::IfThenElseZero(obst_k, hn::Mul(g, py[k])));
        // The obstacle centroid and the application point: where the pixel's obstacle is seen.
        s_px[k] = hn::Add(s_px[k], hn::IfThenElseZero(obst_k, hn::Mul(f, kOcc ? sx[k] : px[k])));
        s_py[k] = hn::Add(s_py[k], hn::IfThenElseZero(obst_k, hn::Mul(f, kOcc ? sy[k] : py[k])));
        s_pz[k] = hn::Add(s_pz[k], hn::IfThenElseZero(obst_k, hn::Mul(f, kOcc ? sz[k] : pz[k])));
        const auto better = hn::And(obst_k, hn::Lt(s, s_min[k]));  // strict: first pixel of a lane wins ties
        s_min[k] = hn::IfThenElse(better, s, s_min[k]);
        s_imin[k] = hn::IfThenElse(hn::RebindMask(di, better), index, s_imin[k]);
        if constexpr (kOcc) s_dmin[k] = hn::IfThenElse(better, qd[k], s_dmin[k]);
      }
    }
    if (raw_count) {
      n_invalid += a.decimate
                       ? static_cast<std::size_t>(hn::GetLane(hn::SumOfLanes(du, inv_u)))
                       : static_cast<std::size_t>(hn::GetLane(hn::SumOfLanes(du, hn::PromoteTo(du, inv_h))));
    }
    acc.counts[1] += static_cast<std::int64_t>(n_manip);
    acc.counts[2] += static_cast<std::int64_t>(n_obst);
    acc.counts[3] += static_cast<std::int64_t>(n_invalid);
    if constexpr (kOcc) acc.hidden += static_cast<std::int64_t>(n_hidden);
    c = c_vec;
    acc.counts[0] += static_cast<std::int64_t>(static_cast<std::size_t>(c) - n_manip - n_obst - n_invalid);
    for (int k = 0; k < K; ++k) {
      CylinderAccum& ca = acc.cyl[static_cast<std::size_t>(k)];
      ca.manipulator += static_cast<std::int64_t>(n_cyl_manip[k]);
      if (!row_any[k]) continue;
      if constexpr (kOcc) {
        ca.hidden += static_cast<std::int64_t>(n_cyl_hidden[k]);
        HWY_ALIGN float dmins[hn::MaxLanes(df)];
        hn::Store(s_dmin[k], df, dmins);
        AddRowSums(ca, n_cyl_obst[k], s_area[k], s_f[k], s_dx[k], s_dy[k], s_px[k], s_py[k], s_pz[k],
                   s_min[k], s_imin[k], depth, row_off, dmins);
      } else {
        AddRowSums(ca, n_cyl_obst[k], s_area[k], s_f[k], s_dx[k], s_dy[k], s_px[k], s_py[k], s_pz[k],
                   s_min[k], s_imin[k], depth, row_off);
      }
    }
    // Row tail (width not a multiple of the vector): the scalar kernel.
    for (; c < a.width; ++c) {
      classify_pixel(a, acc, row_off + static_cast<std::size_t>(c), depth[c], a.col_x[c], a.row_y[r]);
    }
  }
}

template <bool kRawCull, bool kOcc>
void ClassifyRowsCull(const KernelArgs& a, FrameAccum& acc) noexcept {
  switch (a.num_cyl) {
    case 1:
      ClassifyRowsK<1, kRawCull, kOcc>(a, acc);
      break;
    case 2:
      ClassifyRowsK<2, kRawCull, kOcc>(a, acc);
      break;
    case 3:
      ClassifyRowsK<3, kRawCull, kOcc>(a, acc);
      break;
    default:
      ClassifyRowsK<4, kRawCull, kOcc>(a, acc);
      break;
  }
}

template <bool kOcc>
void ClassifyRowsOcc(const KernelArgs& a, FrameAccum& acc) noexcept {
  if (a.raw != nullptr && !a.store_pixels && a.raw_valid_lo <= a.raw_valid_hi) {
    ClassifyRowsCull<true, kOcc>(a, acc);
  } else {
    ClassifyRowsCull<false, kOcc>(a, acc);
  }
}

void ClassifyRows(const KernelArgs& a, FrameAccum& acc) noexcept {
  if (a.conservative) {
    ClassifyRowsOcc<true>(a, acc);
  } else {
    ClassifyRowsOcc<false>(a, acc);
  }
}

#endif  // HWY_TARGET == HWY_SCALAR

}  // namespace HWY_NAMESPACE
}  // namespace proxguard::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <string>
#include <vector>

#include "proxguard/perception/classify.hpp"

namespace proxguard {
namespace detail {

namespace {

struct SimdTargetEntry {
  const char* name;
  bool (*supported)();
  void (*run)(const KernelArgs&, FrameAccum&);
};

// Requirements as Highway 1.0.3 defines its x86 targets (hwy/targets.cc feature groups).
bool has_ssse3() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("ssse3") != 0;
}
bool has_sse4() {
  return has_ssse3() && __builtin_cpu_supports("sse4.1") && __builtin_cpu_supports("sse4.2") &&
         __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("aes");
}
// clang before 16 cannot query f16c, lzcnt and movbe with __builtin_cpu_supports (a compile error
// in the clang sanitizer builds); there, assume them with AVX2 + BMI2 + FMA, which every such x86
// CPU (Intel Haswell, AMD Zen and later) has.
bool has_f16c_lzcnt_movbe() {
#if defined(__clang__) && __clang_major__ < 16
  return true;
#else
  return __builtin_cpu_supports("f16c") && __builtin_cpu_supports("lzcnt") && __builtin_cpu_supports("movbe");
#endif
}
bool has_avx2() {
  return has_sse4() && __builtin_cpu_supports("avx") && __builtin_cpu_supports("avx2") &&
         __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2") && __builtin_cpu_supports("fma") &&
         has_f16c_lzcnt_movbe();
}
bool has_avx3() {
  return has_avx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw");
}
bool always() { return true; }

/// Best first. Only targets foreach_target.h compiled (HWY_TARGETS) are listed.
constexpr SimdTargetEntry kTargets[] = {
#if HWY_TARGETS & HWY_AVX3
    {"AVX3", has_avx3, N_AVX3::ClassifyRows},
#endif
#if HWY_TARGETS & HWY_AVX2
    {"AVX2", has_avx2, N_AVX2::ClassifyRows},
#endif
#if HWY_TARGETS & HWY_SSE4
    {"SSE4", has_sse4, N_SSE4::ClassifyRows},
#endif
#if HWY_TARGETS & HWY_SSSE3
    {"SSSE3", has_ssse3, N_SSSE3::ClassifyRows},
#endif
    {"SCALAR", always, classify_scalar_rows},
};
constexpr int kNumTargets = static_cast<int>(sizeof(kTargets) / sizeof(kTargets[0]));

}  // namespace

int best_simd_target() noexcept {
  for (int i = 0; i < kNumTargets; ++i) {
    if (kTargets[i].supported()) return i;
  }
  return kNumTargets - 1;
}

int find_simd_target(const std::string& name) noexcept {
  for (int i = 0; i < kNumTargets; ++i) {
    if (name == kTargets[i].name && kTargets[i].supported()) return i;
  }
  return -1;
}

const char* simd_target_name(int target) noexcept { return kTargets[target].name; }

void classify_simd(const KernelArgs& a, FrameAccum& acc, int target) noexcept {
  kTargets[target].run(a, acc);
}

}  // namespace detail

const char* simd_target_name() { return detail::simd_target_name(detail::best_simd_target()); }

std::vector<std::string> simd_targets() {
  std::vector<std::string> names;
  for (const auto& t : detail::kTargets) {
    if (t.supported()) names.emplace_back(t.name);
  }
  return names;
}

}  // namespace proxguard
#endif  // HWY_ONCE
