"""The editor side: a language server (`animotion lsp`, needs the `lsp` extra), built on
`analysis` (what to show, no LSP types) and `index` (every name and where it is)."""
