"""Everything a person or a program reads: console text, Markdown, CSV, strict JSON and the
self-contained HTML pages, rendered from typed results (and from the batch store's stored
records). One HTML helper (:mod:`.html`) and one set of number formats (:mod:`.cells`); nothing
here computes or judges, it only shows."""
