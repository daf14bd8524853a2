//! Multi-head attention with an additive key mask and a learned per-head geometric bias
//! (Vaswani et al. 2017; as used by Kool et al. 2019). candle-nn has no such layer and its
//! fused kernels have no backward, so it is composed of `Linear`, reshapes, batched matmuls and
//! `ops::softmax`.

use candle_core::{D, Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder, linear};

use super::AttentionConfig;

/// `softmax(Q Kᵀ / √d_h − s_h · G + M) V` per head `h`, where `G` is a geometric distance
/// between each query and key (larger = farther) and `M` the additive key mask.
#[derive(Clone, Debug)]
pub(crate) struct MultiHeadAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    /// `[1, H, 1, 1]`: how strongly each head prefers near keys.
    geo_scale: Tensor,
    heads: usize,
    head_dim: usize,
}

impl MultiHeadAttention {
    pub(crate) fn new(cfg: &AttentionConfig, vb: VarBuilder) -> Result<Self> {
        let d = cfg.d_model;
        let geo_scale = vb
            .get_with_hints(cfg.heads, "geo_scale", candle_nn::Init::Const(1.0))?
            .reshape((1, cfg.heads, 1, 1))?;
        Ok(Self {
            q: linear(d, d, vb.pp("q"))?,
            k: linear(d, d, vb.pp("k"))?,
            v: linear(d, d, vb.pp("v"))?,
            o: linear(d, d, vb.pp("o"))?,
            geo_scale,
            heads: cfg.heads,
            head_dim: d / cfg.heads,
        })
    }

    /// `[N, L, d]` → `[N, H, L, d_h]`.
    fn split(&self, x: &Tensor) -> Result<Tensor> {
        let (n, l, _) = x.dims3()?;
        x.reshape((n, l, self.heads, self.head_dim))?
            .transpose(1, 2)?
            .contiguous()
    }

    /// `queries [N, Lq, d]`, `keys [N, Lk, d]`, `geo [N, Lq, Lk]`, `key_mask [N, Lk]` →
    /// `[N, Lq, d]`. Every row of `key_mask` must admit at least one key.
    pub(crate) fn forward(
        &self,
        queries: &Tensor,
        keys: &Tensor,
        geo: &Tensor,
        key_mask: &Tensor,
    ) -> Result<Tensor> {
        let (n, lq, d) = queries.dims3()?;
        let lk = keys.dim(1)?;
        let q = self.split(&self.q.forward(queries)?)?;
        let k = self.split(&self.k.forward(keys)?)?;
        let v = self.split(&self.v.forward(keys)?)?;
        let scores = (q.matmul(&k.t()?.contiguous()?)? / (self.head_dim as f64).sqrt())?;
        let bias = geo.unsqueeze(1)?.broadcast_mul(&self.geo_scale)?;
        let mask = key_mask.reshape((n, 1, 1, lk))?;
        let scores = (scores - bias)?.broadcast_add(&mask)?;
        let attn = candle_nn::ops::softmax(&scores, D::Minus1)?;
        let out = attn
            .matmul(&v)?
            .transpose(1, 2)?
            .contiguous()?
            .reshape((n, lq, d))?;
        self.o.forward(&out)
    }
}
