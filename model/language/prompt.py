"""The fixed prompt around the scan tokens, shared by inference and training."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from graphwrit3r.model.language.codec import objects_prefix_text
from graphwrit3r.schemas.decoder_language import BinnedObject

POINTS_SLOT = "{points}"


class PromptBuilder:
    """Embeds ``prefix <|point_start|> scan tokens <|point_end|> suffix [given objects]``."""

    def __init__(self, tokenizer, template: str) -> None:
        if POINTS_SLOT not in template:
            raise ValueError(f"prompt template must contain {POINTS_SLOT}")
        prefix, _, suffix = template.partition(POINTS_SLOT)
        self.tokenizer = tokenizer
        self.prefix_ids = torch.tensor(tokenizer.encode(prefix, add_special_tokens=False), dtype=torch.long)
        self.suffix_ids = torch.tensor(tokenizer.encode(suffix, add_special_tokens=False), dtype=torch.long)

    def embeds(self, model, scene_tokens: torch.Tensor, given: Sequence[BinnedObject] | None = None) -> torch.Tensor:
        """[T, H] input embeddings for one scene; ``scene_tokens`` are already projected to H."""
        device = scene_tokens.device
        embed = model.llm.get_input_embeddings()
        parts = [embed(self.prefix_ids.to(device)), scene_tokens.to(embed.weight.dtype), embed(self.suffix_ids.to(device))]
        if given is not None:
            ids = self.tokenizer.encode(objects_prefix_text(given), add_special_tokens=False)
            parts.append(embed(torch.tensor(ids, dtype=torch.long, device=device)))
        return torch.cat(parts, dim=0)
