import numpy as np

from graphwrit3r.model.query.text_embedding import EMBEDDING_DIM, TextEmbedder


def test_embeddings_are_normalised_and_synonyms_are_closer(monkeypatch):
    embedder = TextEmbedder.shared()
    vectors = embedder.encode(["couch", "sofa", "kettle"])
    assert vectors.shape == (3, EMBEDDING_DIM)
    assert np.allclose(np.linalg.norm(vectors, axis=1), 1.0, atol=1e-5)
    sims = embedder.similarity(["couch"], ["sofa", "kettle"])[0]
    assert sims[0] > sims[1] + 0.2
    assert embedder.encode([]).shape == (0, EMBEDDING_DIM)


def test_cache_is_bounded_and_keeps_answers_stable(monkeypatch):
    embedder = TextEmbedder.shared()
    first = embedder.encode(["lamp"])
    monkeypatch.setattr(embedder, "_max_cached", 2)
    embedder.encode(["a chair", "a table", "a bed"])
    assert len(embedder._cache) == 2 and "lamp" not in embedder._cache
    assert np.allclose(embedder.encode(["lamp"]), first, atol=1e-6)
