//! The CLIP text encoder (transformers' `CLIPTextModel`, the `text_encoder/` of a diffusers
//! folder), built from its `config.json` so that any width and depth loads. candle's own
//! CLIP config has private fields and fixed presets, hence this small re-implementation:
//! token + position embeddings, pre-LayerNorm causal self-attention blocks with a
//! (quick-)GELU MLP, and a final LayerNorm whose output conditions the UNet.

use crate::config::ClipSpec;
use candle_core::{DType, Device, Module, Result, Tensor, D};
use candle_nn::{embedding, layer_norm, linear, Embedding, LayerNorm, Linear, VarBuilder};

struct Layer {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    ln1: LayerNorm,
    ln2: LayerNorm,
    fc1: Linear,
    fc2: Linear,
}

/// A CLIP text transformer.
pub struct ClipText {
    spec: ClipSpec,
    token: Embedding,
    position: Embedding,
    layers: Vec<Layer>,
    final_ln: LayerNorm,
}

impl ClipText {
    /// Builds the model from `vb` (rooted at the weight file). Names start with `text_model.`
    /// as in released SD 1.5 folders; files saved by transformers ≥ 5 drop that prefix (found
    /// by the parity fixtures), and those load too.
    pub fn new(vb: VarBuilder, spec: &ClipSpec) -> Result<Self> {
        let prefixed = vb.contains_tensor("text_model.embeddings.token_embedding.weight")
            || !vb.contains_tensor("embeddings.token_embedding.weight");
        let vb = if prefixed { vb.pp("text_model") } else { vb };
        let (d, eps) = (spec.hidden_size, spec.layer_norm_eps);
        let e = vb.pp("embeddings");
        let token = embedding(spec.vocab_size, d, e.pp("token_embedding"))?;
        let position = embedding(spec.max_position_embeddings, d, e.pp("position_embedding"))?;
        let layers = (0..spec.num_hidden_layers)
            .map(|i| {
                let l = vb.pp("encoder").pp("layers").pp(i.to_string());
                let a = l.pp("self_attn");
                Ok(Layer {
                    q: linear(d, d, a.pp("q_proj"))?,
                    k: linear(d, d, a.pp("k_proj"))?,
                    v: linear(d, d, a.pp("v_proj"))?,
                    out: linear(d, d, a.pp("out_proj"))?,
                    ln1: layer_norm(d, eps, l.pp("layer_norm1"))?,
                    ln2: layer_norm(d, eps, l.pp("layer_norm2"))?,
                    fc1: linear(d, spec.intermediate_size, l.pp("mlp").pp("fc1"))?,
                    fc2: linear(spec.intermediate_size, d, l.pp("mlp").pp("fc2"))?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let final_ln = layer_norm(d, eps, vb.pp("final_layer_norm"))?;
        Ok(Self { spec: spec.clone(), token, position, layers, final_ln })
    }

    /// The model's shape.
    pub fn spec(&self) -> &ClipSpec {
        &self.spec
    }

    fn causal_mask(n: usize, dev: &Device, dtype: DType) -> Result<Tensor> {
        let m: Vec<f32> = (0..n).flat_map(|i| (0..n).map(move |j| if j > i { f32::MIN } else { 0.0 })).collect();
        Tensor::from_vec(m, (n, n), dev)?.to_dtype(dtype)
    }

    /// Token ids (B, L) → last hidden state (B, L, hidden_size).
    pub fn forward(&self, ids: &Tensor) -> Result<Tensor> {
        let (b, n) = ids.dims2()?;
        let dev = ids.device();
        let pos = Tensor::arange(0u32, n as u32, dev)?;
        let mut x = self.token.forward(ids)?.broadcast_add(&self.position.forward(&pos)?)?;
        let heads = self.spec.num_attention_heads;
        let hd = self.spec.hidden_size / heads;
        let mask = Self::causal_mask(n, dev, x.dtype())?;
        let scale = 1.0 / (hd as f64).sqrt();
        for l in &self.layers {
            let r = x.clone();
            let h = l.ln1.forward(&x)?;
            let split = |t: Tensor| t.reshape((b, n, heads, hd))?.transpose(1, 2)?.contiguous();
            let q = split((l.q.forward(&h)? * scale)?)?;
            let k = split(l.k.forward(&h)?)?;
            let v = split(l.v.forward(&h)?)?;
            let att = q.matmul(&k.t()?)?.broadcast_add(&mask)?;
            let att = candle_nn::ops::softmax(&att, D::Minus1)?;
            let o = att.matmul(&v)?.transpose(1, 2)?.reshape((b, n, heads * hd))?;
            x = (l.out.forward(&o)? + r)?;
            let r = x.clone();
            let h = l.fc1.forward(&l.ln2.forward(&x)?)?;
            let h = if self.spec.quick_gelu { (&h * candle_nn::ops::sigmoid(&(&h * 1.702)?)?)? } else { h.gelu_erf()? };
            x = (l.fc2.forward(&h)? + r)?;
        }
        self.final_ln.forward(&x)
    }
}
