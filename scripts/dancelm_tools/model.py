"""The dance model: a GPT-2 style decoder (the PyTorch reference network).

This is the network that training uses and that the native sampler (native/core/
transformer.cpp) reimplements; a parity test holds the two to 1e-4 on the same weights.

    token + learned position embeddings
    n_layer x [x + attn(ln_1(x)), x + mlp(ln_2(x))]    (pre-LayerNorm blocks)
    ln_f, then logits = h @ wte.T                       (output tied to the token embedding)

Attention is causal multi-head attention; the MLP is Linear(C, 4C) -> exact (erf) GELU ->
Linear(4C, C). Every Linear and LayerNorm has a bias; LayerNorm eps is 1e-5.

Two ways to run it:
- `forward(idx)`: the whole sequence at once (training, scoring); uses
  scaled_dot_product_attention.
- `forward_cached(idx, cache)`: appends `idx` to a `KVCache` and returns the logits of the
  new positions; the reference decoding path (benchmark, parity of incremental decoding).

Names to import: GPTConfig, GPT, KVCache, CONFIGS, config_for.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import torch
import torch.nn as nn
import torch.nn.functional as F

from dancelm_tools.model_sizes import CONFIGS


@dataclass
class GPTConfig:
    vocab_size: int = 300  # set from the tokenizer (Tokenizer.vocab_size)
    block_size: int = 1024  # context window in tokens
    n_layer: int = 6
    n_head: int = 8
    n_embd: int = 256
    dropout: float = 0.0  # training only; the model file does not need it

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "GPTConfig":
        known = {f.name for f in fields(GPTConfig)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown model config fields: {sorted(unknown)}")
        return GPTConfig(**d)

    def validate(self) -> None:
        for name in ("vocab_size", "block_size", "n_layer", "n_head", "n_embd"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) <= 0:
                raise ValueError(f"model config: {name} must be a positive integer")
        if self.n_embd % self.n_head:
            raise ValueError("model config: n_embd must be divisible by n_head")


# The named sizes (vocab_size comes from the tokenizer) are model_sizes.CONFIGS.


def config_for(name: str, vocab_size: int, **overrides) -> GPTConfig:
    if name not in CONFIGS:
        raise ValueError(f"unknown config '{name}', expected one of {sorted(CONFIGS)}")
    cfg = GPTConfig(vocab_size=vocab_size, **{**CONFIGS[name], **overrides})
    cfg.validate()
    return cfg


class KVCache:
    """Keys and values of every layer for positions 0..length-1, preallocated to the window."""

    def __init__(self, config: GPTConfig, batch: int, dtype=torch.float32, device="cpu"):
        hd = config.n_embd // config.n_head
        shape = (batch, config.n_head, config.block_size, hd)
        self.k = [torch.zeros(shape, dtype=dtype, device=device) for _ in range(config.n_layer)]
        self.v = [torch.zeros(shape, dtype=dtype, device=device) for _ in range(config.n_layer)]
        self.length = 0


class CausalSelfAttention(nn.Module):
    def __init__(self, config: GPTConfig):
        super().__init__()
        self.n_head = config.n_head
        self.n_embd = config.n_embd
        self.c_attn = nn.Linear(config.n_embd, 3 * config.n_embd)
        self.c_proj = nn.Linear(config.n_embd, config.n_embd)
        self.dropout = config.dropout

    def _heads(self, x: torch.Tensor):
        B, T, C = x.shape
        q, k, v = self.c_attn(x).split(C, dim=2)
        shape = (B, T, self.n_head, C // self.n_head)
        return (t.view(shape).transpose(1, 2) for t in (q, k, v))  # (B, H, T, hd)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, T, C = x.shape
        q, k, v = self._heads(x)
        y = F.scaled_dot_product_attention(
            q, k, v, is_causal=True, dropout_p=self.dropout if self.training else 0.0
        )
        return self.c_proj(y.transpose(1, 2).contiguous().view(B, T, C))

    def forward_cached(
        self, x: torch.Tensor, k_cache: torch.Tensor, v_cache: torch.Tensor, start: int
    ) -> torch.Tensor:
        """Attention of the new positions start..start+T-1 over the cache and themselves."""
        B, T, C = x.shape
        q, k, v = self._heads(x)
        k_cache[:, :, start : start + T] = k
        v_cache[:, :, start : start + T] = v
        keys, values = k_cache[:, :, : start + T], v_cache[:, :, : start + T]
        att = (q @ keys.transpose(-2, -1)) / math.sqrt(q.size(-1))  # (B, H, T, start+T)
        # New position i sees cached positions and new positions up to itself.
        mask = torch.ones(T, start + T, dtype=torch.bool, device=x.device).tril(diagonal=start)
        att = att.masked_fill(~mask, float("-inf")).softmax(dim=-1)
        y = att @ values
        return self.c_proj(y.transpose(1, 2).contiguous().view(B, T, C))


class MLP(nn.Module):
    def __init__(self, config: GPTConfig):
        super().__init__()
        self.c_fc = nn.Linear(config.n_embd, 4 * config.n_embd)
        self.c_proj = nn.Linear(4 * config.n_embd, config.n_embd)
        self.dropout = nn.Dropout(config.dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.dropout(self.c_proj(F.gelu(self.c_fc(x))))


class Block(nn.Module):
    def __init__(self, config: GPTConfig):
        super().__init__()
        self.ln_1 = nn.LayerNorm(config.n_embd)
        self.attn = CausalSelfAttention(config)
        self.ln_2 = nn.LayerNorm(config.n_embd)
        self.mlp = MLP(config)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.ln_1(x))
        return x + self.mlp(self.ln_2(x))

    def forward_cached(self, x, k_cache, v_cache, start):
        x = x + self.attn.forward_cached(self.ln_1(x), k_cache, v_cache, start)
        return x + self.mlp(self.ln_2(x))


class GPT(nn.Module):
    def __init__(self, config: GPTConfig):
        super().__init__()
        config.validate()
        self.config = config
        self.transformer = nn.ModuleDict(
            dict(
                wte=nn.Embedding(config.vocab_size, config.n_embd),
                wpe=nn.Embedding(config.block_size, config.n_embd),
                drop=nn.Dropout(config.dropout),
                h=nn.ModuleList([Block(config) for _ in range(config.n_layer)]),
                ln_f=nn.LayerNorm(config.n_embd),
            )
        )
        self.apply(self._init_weights)
        # GPT-2: residual projections scaled down by depth.
        for name, p in self.named_parameters():
            if name.endswith("c_proj.weight"):
                nn.init.normal_(p, mean=0.0, std=0.02 / math.sqrt(2 * config.n_layer))

    @staticmethod
    def _init_weights(module: nn.Module) -> None:
        if isinstance(module, nn.Linear):
            nn.init.normal_(module.weight, mean=0.0, std=0.02)
            nn.init.zeros_(module.bias)
        elif isinstance(module, nn.Embedding):
            nn.init.normal_(module.weight, mean=0.0, std=0.02)

    def num_params(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def _embed(self, idx: torch.Tensor, start: int) -> torch.Tensor:
        T = idx.size(1)
        if start + T > self.config.block_size:
            raise ValueError(
                f"sequence of {start + T} tokens exceeds the window of {self.config.block_size}"
            )
        pos = torch.arange(start, start + T, device=idx.device)
        return self.transformer.drop(self.transformer.wte(idx) + self.transformer.wpe(pos))

    def _logits(self, x: torch.Tensor) -> torch.Tensor:
        return self.transformer.ln_f(x) @ self.transformer.wte.weight.T  # tied output

    def forward(self, idx: torch.Tensor, targets: torch.Tensor | None = None):
        """idx (B, T) -> logits (B, T, vocab); with targets, also the mean cross-entropy
        (nats) over targets != -1."""
        x = self._embed(idx, 0)
        for block in self.transformer.h:
            x = block(x)
        logits = self._logits(x)
        if targets is None:
            return logits
        loss = F.cross_entropy(
            logits.view(-1, logits.size(-1)), targets.reshape(-1), ignore_index=-1
        )
        return logits, loss

    def new_cache(self, batch: int) -> KVCache:
        p = self.transformer.wte.weight
        return KVCache(self.config, batch, dtype=p.dtype, device=p.device)

    @torch.no_grad()
    def forward_cached(self, idx: torch.Tensor, cache: KVCache) -> torch.Tensor:
        """Appends idx (B, T) to the cache; logits (B, T, vocab) of the new positions."""
        start = cache.length
        x = self._embed(idx, start)
        for i, block in enumerate(self.transformer.h):
            x = block.forward_cached(x, cache.k[i], cache.v[i], start)
        cache.length = start + idx.size(1)
        return self._logits(x)

    @torch.no_grad()
    def token_log_probs(self, idx: torch.Tensor) -> torch.Tensor:
        """idx (B, T) -> (B, T-1): log p(idx[:, t] | idx[:, :t]) in nats, for t >= 1."""
        logp = self.forward(idx).log_softmax(dim=-1)
        return logp[:, :-1].gather(-1, idx[:, 1:, None]).squeeze(-1)
