"""The decoder's output language: the metres <-> bins codec, its grammars, the tokenizer and the prompt."""
