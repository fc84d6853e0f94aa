from graphwrit3r.model.checkpoint.factory import new_tokenizer
from graphwrit3r.model.language.tokenizer import JSON_PIECES, bin_token_ids, single_token_ids


def test_bins_and_pieces_are_single_tokens_and_text_round_trips():
    tok = new_tokenizer()
    ids = bin_token_ids(tok)
    assert ids is not None and len(set(ids)) == 1280
    assert single_token_ids(tok, JSON_PIECES) is not None
    assert single_token_ids(tok, ["chair", "standing on"]) is not None
    text = '{"objects":[{"id":0,"label":"kettle é","center":[12,1279,5],"size":[3,4,5],"yaw":640}],"relationships":[]}'
    enc = tok.encode(text, add_special_tokens=False)
    assert tok.decode(enc) == text
    # bins, keys and a trained label are one token each; the unknown label is spelled in bytes
    assert len(tok.encode('{"id":0,"label":"chair","center":[12,1279,5]', add_special_tokens=False)) == 11


def test_single_token_ids_agree_with_encode_one_text_at_a_time():
    tok = new_tokenizer()
    texts = [str(i) for i in range(1300)] + ["chair", "standing on", "kettle é", "12345", ""]
    one_by_one = [tok.encode(text, add_special_tokens=False) for text in texts]
    singles = [ids[0] for ids in one_by_one[:1280]]
    assert bin_token_ids(tok) == singles
    assert single_token_ids(tok, [str(i) for i in range(1281)]) is None  # 1280 is no bin: spelled in digits
    assert single_token_ids(tok, ["12345"]) is None and single_token_ids(tok, []) == []
    tok.backend_tokenizer.enable_truncation(max_length=1)  # a backend set up to cut: the per-text path
    assert single_token_ids(tok, ["chair", "standing on"]) == [one_by_one[1300][0], one_by_one[1301][0]]
