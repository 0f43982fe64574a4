#!/usr/bin/env python3
"""Parity fixtures for strandhead's diffusion mode, made with the reference libraries.

Run once by a developer (nothing here runs at test time):

    python3 -m venv out/pyenv
    out/pyenv/bin/pip install torch diffusers transformers safetensors open_clip_torch
    out/pyenv/bin/python bench/diffusers_parity.py crates/guide/tests/fixtures/diffusers

It writes, under OUT:

* ``weights/normal-aligned-sd1.5/`` — a diffusers Stable Diffusion folder saved with
  ``save_pretrained`` (model_index.json, unet/, vae/, text_encoder/, tokenizer/, scheduler/),
  randomly initialised with the SD 1.5 architecture at a reduced width: the same block types
  (3 × CrossAttnDownBlock2D + DownBlock2D, mirrored up blocks, UNetMidBlock2DCrossAttn),
  two layers per block, the same attention layout (8 heads, one transformer per block,
  conv proj_in/proj_out), the VAE's four DownEncoderBlock2D with a mid-block attention, the
  CLIP text encoder with quick-GELU and 77 positions, and SD 1.5's DDIM scheduler config.
  The VAE folder holds the fp32 file and the fp16 variant (``*.fp16.safetensors``); the UNet
  and the ControlNet (the largest) only the fp16 variant, their weights drawn as exact fp16
  values so that an f32 load reproduces the f32 references. UNet and ControlNet use SD 1.5's
  32 norm groups (candle's UNet blocks ignore other values). The text encoder file also carries the int64 ``text_model.embeddings.position_ids`` that
  older transformers exports contain (newer ones drop it), so the loader meets both.
* ``weights/controlnet-normal-sd1.5/`` — a ControlNetModel of the same reduced width.
* ``tokenizer/`` — the real CLIP BPE vocabulary (49 408 tokens) as vocab.json + merges.txt
  (SD 1.5's layout), built from the merges list that open_clip_torch ships; the reference
  ids come from transformers' CLIPTokenizer over these files.
* ``reference.safetensors`` + ``reference.json`` — outputs of diffusers/transformers for fixed
  inputs: token ids and last_hidden_state for a few prompts, the VAE posterior mean and std
  of a fixed image, the UNet's output (cond and uncond) at two timesteps, the ControlNet
  residuals for a fixed normal map and the UNet output with them, one DDIM step, and the
  scheduler's ᾱ_t.
* ``manifest_sd15.json`` (in OUT's parent when ``--manifest`` is given a path) — every
  state-dict key with its shape and dtype of the full-size SD 1.5 UNet, VAE, text encoder and
  the SD 1.5 normal ControlNet, built on the meta device from the official configs.

All randomness is seeded; rerunning gives the same files (for a given torch version).
"""

import argparse
import gzip
import json
import os
import shutil
import sys

import torch


def sd15_unet_kwargs(width, cross_dim, sample_size, groups):
    """SD 1.5's UNet2DConditionModel config with the channel widths scaled by `width`."""
    return dict(
        sample_size=sample_size,
        in_channels=4,
        out_channels=4,
        center_input_sample=False,
        flip_sin_to_cos=True,
        freq_shift=0,
        down_block_types=("CrossAttnDownBlock2D", "CrossAttnDownBlock2D", "CrossAttnDownBlock2D", "DownBlock2D"),
        up_block_types=("UpBlock2D", "CrossAttnUpBlock2D", "CrossAttnUpBlock2D", "CrossAttnUpBlock2D"),
        block_out_channels=tuple(width),
        layers_per_block=2,
        downsample_padding=1,
        mid_block_scale_factor=1,
        act_fn="silu",
        norm_num_groups=groups,
        norm_eps=1e-5,
        cross_attention_dim=cross_dim,
        attention_head_dim=8,
    )


def sd15_vae_kwargs(width, sample_size, groups):
    return dict(
        in_channels=3,
        out_channels=3,
        down_block_types=("DownEncoderBlock2D",) * 4,
        up_block_types=("UpDecoderBlock2D",) * 4,
        block_out_channels=tuple(width),
        layers_per_block=2,
        act_fn="silu",
        latent_channels=4,
        norm_num_groups=groups,
        sample_size=sample_size,
        scaling_factor=0.18215,
    )


def sd15_clip_kwargs(hidden, layers, heads, inter):
    return dict(
        vocab_size=49408,
        hidden_size=hidden,
        intermediate_size=inter,
        num_hidden_layers=layers,
        num_attention_heads=heads,
        max_position_embeddings=77,
        hidden_act="quick_gelu",
        layer_norm_eps=1e-5,
        bos_token_id=0,
        eos_token_id=2,
        pad_token_id=1,
        projection_dim=hidden,
    )


SD15_SCHEDULER = dict(
    num_train_timesteps=1000,
    beta_start=0.00085,
    beta_end=0.012,
    beta_schedule="scaled_linear",
    clip_sample=False,
    set_alpha_to_one=False,
    steps_offset=1,
    prediction_type="epsilon",
)

PROMPTS = [
    "",
    "a man with long wavy hair, black background, normal map, front view, only head",
    "A woman's  Afro-textured HAIR: 4c coils, left side view!",
    "a portrait of a bald old man with a grey beard, back view, only head",
]


def bpe_files(out_dir):
    """vocab.json + merges.txt of CLIP's BPE, from the merges list open_clip ships."""
    import open_clip.tokenizer as oct

    merges_path = oct.default_bpe()
    with gzip.open(merges_path, "rt", encoding="utf-8") as f:
        lines = f.read().split("\n")
    merges = lines[1 : 49152 - 256 - 2 + 1]
    merge_pairs = [tuple(m.split()) for m in merges]
    byte_chars = list(oct.bytes_to_unicode().values())
    vocab = byte_chars + [c + "</w>" for c in byte_chars]
    vocab += ["".join(p) for p in merge_pairs]
    vocab += ["<|startoftext|>", "<|endoftext|>"]
    assert len(vocab) == 49408, len(vocab)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "vocab.json"), "w", encoding="utf-8") as f:
        json.dump({t: i for i, t in enumerate(vocab)}, f, ensure_ascii=False)
    with open(os.path.join(out_dir, "merges.txt"), "w", encoding="utf-8") as f:
        f.write("#version: 0.2\n" + "\n".join(merges) + "\n")


def seeded(shape, seed):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(shape, generator=g, dtype=torch.float32)


def randomise(model, seed, fp16_values=False):
    """Every parameter drawn from N(0, σ²) with σ = 1/√fan_in (zero convs included, so the
    ControlNet's residuals are not all zero as at diffusers' init), norms around 1."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in sorted(model.named_parameters()):
            if p.ndim == 1:
                base = 1.0 if ("norm" in name and name.endswith("weight")) else 0.0
                p.copy_(base + 0.1 * torch.randn(p.shape, generator=g))
            else:
                fan_in = max(1, p[0].numel())
                p.copy_(torch.randn(p.shape, generator=g) / fan_in**0.5)
            if fp16_values:
                p.copy_(p.half().float())


def save_variants(model, folder):
    import copy

    model.save_pretrained(folder, safe_serialization=True)
    # A copy: rounding the model itself would change the reference outputs.
    copy.deepcopy(model).to(torch.float16).save_pretrained(folder, safe_serialization=True, variant="fp16")


def text_model_key(k):
    """transformers ≥ 5 saves CLIPTextModel without the `text_model.` prefix; released SD 1.5
    folders (and every export by older transformers) have it."""
    return k if k.startswith("text_model.") else "text_model." + k


def add_position_ids(text_dir):
    """Writes the text encoder as released SD 1.5 folders have it: `text_model.` keys plus the
    int64 position_ids buffer older transformers versions saved."""
    from safetensors.torch import load_file, save_file

    path = os.path.join(text_dir, "model.safetensors")
    sd = {text_model_key(k): v for k, v in load_file(path).items()}
    sd["text_model.embeddings.position_ids"] = torch.arange(77, dtype=torch.int64)[None, :]
    save_file(sd, path, metadata={"format": "pt"})


def build_fixtures(out):
    from diffusers import AutoencoderKL, ControlNetModel, DDIMScheduler, UNet2DConditionModel
    from safetensors.torch import save_file
    from transformers import CLIPTextConfig, CLIPTextModel, CLIPTokenizer

    torch.manual_seed(0)
    # Reduced width (fixtures stay a few MB); the text width is small because the token
    # embedding has the real vocabulary's 49 408 rows.
    # UNet and ControlNet keep SD 1.5's 32 norm groups (candle's UNet blocks ignore the
    # config's value), hence 32 channels per block; the VAE honours its config (8 groups).
    width, cross, latent, pixels, groups = [32, 32, 32, 32], 8, 16, 128, 32
    sd_dir = os.path.join(out, "weights", "normal-aligned-sd1.5")
    cn_dir = os.path.join(out, "weights", "controlnet-normal-sd1.5")
    for d in (sd_dir, cn_dir):
        shutil.rmtree(d, ignore_errors=True)

    # SD 1.5's tokenizer/ layout: vocab.json + merges.txt + special_tokens_map.json.
    tok_dir = os.path.join(sd_dir, "tokenizer")
    bpe_files(tok_dir)
    special = {"bos_token": "<|startoftext|>", "eos_token": "<|endoftext|>", "pad_token": "<|endoftext|>", "unk_token": "<|endoftext|>"}
    with open(os.path.join(tok_dir, "special_tokens_map.json"), "w") as f:
        json.dump(special, f, indent=2)
    with open(os.path.join(tok_dir, "tokenizer_config.json"), "w") as f:
        json.dump(dict(special, model_max_length=77, tokenizer_class="CLIPTokenizer", do_lower_case=True), f, indent=2)
    tokenizer = CLIPTokenizer(os.path.join(tok_dir, "vocab.json"), os.path.join(tok_dir, "merges.txt"))

    text = CLIPTextModel(CLIPTextConfig(**sd15_clip_kwargs(cross, 2, 2, 4 * cross))).eval()
    randomise(text, 1)
    # fp32 only: the fp16 variant of the text encoder would add most of a MB (the embedding);
    # a dtype=f16 load falls back to model.safetensors for it, as for any folder without one.
    text.save_pretrained(os.path.join(sd_dir, "text_encoder"), safe_serialization=True)
    add_position_ids(os.path.join(sd_dir, "text_encoder"))

    unet = UNet2DConditionModel(**sd15_unet_kwargs(width, cross, latent, groups)).eval()
    randomise(unet, 2, fp16_values=True)
    # The fp16 variant only (size): its weights are exactly fp16 values, so loading it in f32
    # reproduces the f32 reference outputs.
    unet.to(torch.float16).save_pretrained(os.path.join(sd_dir, "unet"), safe_serialization=True, variant="fp16")
    unet.to(torch.float32)

    vae = AutoencoderKL(**sd15_vae_kwargs([16, 16, 16, 16], pixels, 8)).eval()
    randomise(vae, 3)
    save_variants(vae, os.path.join(sd_dir, "vae"))

    controlnet = ControlNetModel(
        conditioning_embedding_out_channels=(8, 8, 16, 16),
        **{k: v for k, v in sd15_unet_kwargs(width, cross, latent, groups).items() if k not in ("out_channels", "up_block_types", "center_input_sample", "sample_size")},
    ).eval()
    randomise(controlnet, 4, fp16_values=True)
    controlnet.to(torch.float16).save_pretrained(cn_dir, safe_serialization=True, variant="fp16")
    controlnet.to(torch.float32)

    scheduler = DDIMScheduler(**SD15_SCHEDULER)
    scheduler.save_pretrained(os.path.join(sd_dir, "scheduler"))
    with open(os.path.join(sd_dir, "model_index.json"), "w") as f:
        json.dump(
            {
                "_class_name": "StableDiffusionPipeline",
                "scheduler": ["diffusers", "DDIMScheduler"],
                "text_encoder": ["transformers", "CLIPTextModel"],
                "tokenizer": ["transformers", "CLIPTokenizer"],
                "unet": ["diffusers", "UNet2DConditionModel"],
                "vae": ["diffusers", "AutoencoderKL"],
            },
            f,
            indent=2,
        )

    refs, meta = {}, {"prompts": PROMPTS}
    with torch.no_grad():
        ids = tokenizer(PROMPTS, padding="max_length", max_length=77, truncation=True, return_tensors="pt").input_ids
        refs["token_ids"] = ids.to(torch.int64)
        hidden = text(ids).last_hidden_state
        refs["last_hidden_state"] = hidden.contiguous()
        uncond, cond = hidden[0:1], hidden[1:2]

        image = (torch.rand((1, 3, pixels, pixels), generator=torch.Generator().manual_seed(5)) * 2 - 1)
        refs["vae_input"] = image
        dist = vae.encode(image).latent_dist
        refs["vae_mean"] = dist.mean.contiguous()
        refs["vae_std"] = dist.std.contiguous()
        refs["vae_decoded"] = vae.decode(dist.mean).sample.contiguous()

        x_t = seeded((1, 4, latent, latent), 6)
        refs["x_t"] = x_t
        meta["timesteps"] = [21, 781]
        for t in meta["timesteps"]:
            refs[f"unet_uncond_t{t}"] = unet(x_t, t, encoder_hidden_states=uncond).sample.contiguous()
            refs[f"unet_cond_t{t}"] = unet(x_t, t, encoder_hidden_states=cond).sample.contiguous()

        normal_map = torch.rand((1, 3, pixels, pixels), generator=torch.Generator().manual_seed(7))
        refs["control_image"] = normal_map
        t_c, scale = 500, 0.8
        meta["control_t"], meta["control_scale"] = t_c, scale
        down, mid = controlnet(
            x_t, t_c, encoder_hidden_states=cond, controlnet_cond=normal_map, conditioning_scale=scale, return_dict=False
        )
        meta["control_down"] = len(down)
        for i, r in enumerate(down):
            refs[f"control_down_{i}"] = r.contiguous()
        refs["control_mid"] = mid.contiguous()
        refs["unet_controlled"] = unet(
            x_t, t_c, encoder_hidden_states=cond, down_block_additional_residuals=down, mid_block_additional_residual=mid
        ).sample.contiguous()

        # One DDIM step (η = 0) of the CFG-guided UNet, as in HumanNorm's MSDS loop.
        scheduler.set_timesteps(21)
        t_d = int(scheduler.timesteps[10])
        prev_t = t_d - scheduler.config.num_train_timesteps // scheduler.num_inference_steps
        meta["ddim_t"], meta["ddim_prev_t"], meta["ddim_cfg"] = t_d, prev_t, 7.5
        eu = unet(x_t, t_d, encoder_hidden_states=uncond).sample
        ec = unet(x_t, t_d, encoder_hidden_states=cond).sample
        eps = eu + 7.5 * (ec - eu)
        step = scheduler.step(eps, t_d, x_t, eta=0.0)
        refs["ddim_eps"] = eps.contiguous()
        refs["ddim_prev_sample"] = step.prev_sample.contiguous()
        refs["ddim_pred_original"] = step.pred_original_sample.contiguous()
        refs["alphas_cumprod"] = scheduler.alphas_cumprod.to(torch.float64)

        # candle's UNet blocks use the tanh approximation of GELU in GEGLU where diffusers uses
        # the exact (erf) GELU; the same outputs with diffusers switched to tanh GELU let the
        # Rust tests check everything else to 1e-4 and measure that one difference.
        import diffusers.models.activations as act

        exact_gelu = act.GEGLU.gelu
        act.GEGLU.gelu = lambda self, gate: torch.nn.functional.gelu(gate, approximate="tanh")
        for t in meta["timesteps"]:
            refs[f"unet_uncond_t{t}_tanh"] = unet(x_t, t, encoder_hidden_states=uncond).sample.contiguous()
            refs[f"unet_cond_t{t}_tanh"] = unet(x_t, t, encoder_hidden_states=cond).sample.contiguous()
        down, mid = controlnet(
            x_t, t_c, encoder_hidden_states=cond, controlnet_cond=normal_map, conditioning_scale=scale, return_dict=False
        )
        for i, r in enumerate(down):
            refs[f"control_down_{i}_tanh"] = r.contiguous()
        refs["control_mid_tanh"] = mid.contiguous()
        refs["unet_controlled_tanh"] = unet(
            x_t, t_c, encoder_hidden_states=cond, down_block_additional_residuals=down, mid_block_additional_residual=mid
        ).sample.contiguous()
        eu = unet(x_t, t_d, encoder_hidden_states=uncond).sample
        ec = unet(x_t, t_d, encoder_hidden_states=cond).sample
        refs["ddim_eps_tanh"] = (eu + 7.5 * (ec - eu)).contiguous()
        act.GEGLU.gelu = exact_gelu

    save_file({k: v.contiguous() for k, v in refs.items()}, os.path.join(out, "reference.safetensors"))
    import diffusers
    import transformers

    meta["versions"] = {"torch": torch.__version__, "diffusers": diffusers.__version__, "transformers": transformers.__version__}
    with open(os.path.join(out, "reference.json"), "w") as f:
        json.dump(meta, f, indent=2)


def full_size_manifest(path):
    """Every state-dict key, shape and dtype of full-size SD 1.5 (UNet, VAE, text encoder) and
    the SD 1.5 normal ControlNet, from the official configs, on the meta device."""
    from diffusers import AutoencoderKL, ControlNetModel, UNet2DConditionModel
    from transformers import CLIPTextConfig, CLIPTextModel

    width = [320, 640, 1280, 1280]
    unet_kw = sd15_unet_kwargs(width, 768, 64, 32)
    models = {}
    with torch.device("meta"):
        models["unet"] = UNet2DConditionModel(**unet_kw)
        models["vae"] = AutoencoderKL(**sd15_vae_kwargs([128, 256, 512, 512], 512, 32))
        models["text_encoder"] = CLIPTextModel(CLIPTextConfig(**sd15_clip_kwargs(768, 12, 12, 3072)))
        cn_kw = {k: v for k, v in unet_kw.items() if k not in ("out_channels", "up_block_types", "center_input_sample", "sample_size")}
        models["controlnet"] = ControlNetModel(conditioning_embedding_out_channels=(16, 32, 96, 256), **cn_kw)
    manifest = {
        "about": "Full-size SD 1.5 (UNet, VAE, CLIP ViT-L/14 text encoder) and SD 1.5 ControlNet state-dict keys, "
        "from diffusers/transformers on the meta device with the official configs; written by bench/diffusers_parity.py",
        "configs": {
            "unet": {k: list(v) if isinstance(v, tuple) else v for k, v in unet_kw.items()},
            "vae": {k: list(v) if isinstance(v, tuple) else v for k, v in sd15_vae_kwargs([128, 256, 512, 512], 512, 32).items()},
            "text_encoder": sd15_clip_kwargs(768, 12, 12, 3072),
            "controlnet": dict(conditioning_embedding_out_channels=[16, 32, 96, 256], **{k: list(v) if isinstance(v, tuple) else v for k, v in cn_kw.items()}),
        },
        "models": {},
    }
    for name, m in models.items():
        sd = m.state_dict()
        if name == "text_encoder":
            sd = {text_model_key(k): v for k, v in sd.items()}
        manifest["models"][name] = {k: {"shape": list(v.shape), "dtype": str(v.dtype).replace("torch.", "")} for k, v in sorted(sd.items())}
        print(f"{name}: {len(sd)} tensors, {sum(v.numel() for v in sd.values()):,} values", file=sys.stderr)
    with open(path, "w") as f:
        json.dump(manifest, f, indent=1, sort_keys=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="fixture folder (e.g. crates/guide/tests/fixtures/diffusers)")
    ap.add_argument("--manifest", help="where to write the full-size key manifest JSON (default OUT/manifest_sd15.json)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    build_fixtures(a.out)
    full_size_manifest(a.manifest or os.path.join(a.out, "manifest_sd15.json"))


if __name__ == "__main__":
    main()
