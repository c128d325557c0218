"""The RMR language server (`rmr lsp`) on the compiler's own front end.

Owns: position conversion between RMR spans (1-based lines, code-point
columns) and LSP positions (0-based lines, UTF-16 columns) in `positions`;
the editor features as plain functions over (text, CheckedProgram) in
`features` (unit-testable without a client); quick fixes keyed by diagnostic
code in `fixes`; the pygls server, a thin layer over them, in `server`.

May import rmr.parser (lexer, parser, formatter), rmr.typecheck and
rmr.diagnostics; never a second parser. Nothing but rmr.cli imports it.
"""
