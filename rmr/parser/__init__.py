"""The parser: source text -> immutable AST (`rmr.parser.ast`) with spans.

Owns the grammar (`grammar.lark`, the syntax spec), the lexer and the
recovering parser driver. Imports only `rmr.diagnostics`.
"""

from rmr.parser.parse import decode_source, grammar_text, lex, parse, parse_file

__all__ = ["decode_source", "grammar_text", "lex", "parse", "parse_file"]
