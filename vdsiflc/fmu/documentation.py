"""documentation/index.html of an FMU: its identity, the declaration's paragraphs in the
version's call names, the logging, and a table of every variable (an FMI 3.0 array as one row)."""

from __future__ import annotations

import html

from vdsiflc.fmu.declaration import ModelDeclaration
from vdsiflc.fmu.versions import FmiVersion


def _rows(decl: ModelDeclaration, v_: FmiVersion) -> list[str]:
    rows = []
    sizes = decl.fmi3_sizes() if v_.array_variables else [1] * len(decl.variables)
    arrays = decl.array_layout() if v_.array_variables else {}
    for vr, v in enumerate(decl.variables):
        if not sizes[vr]:
            continue
        name, start, description = v.name, "" if v.start is None else v.start, v.description
        if vr in arrays:  # one row for the array: its shape, and its elements' starts
            base, shape, description = arrays[vr]
            name = f"{base} [{' x '.join(map(str, shape))}]"
            start = " ".join(f"{m.start:g}" for m in decl.variables[vr:vr + sizes[vr]])
        domain = "" if v.causality == "output" or v.type == "Boolean" else v.domain_text()
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            name, vr, v_.type_names[v.type], v.causality, start, domain, v.unit or "", description)) + "</tr>")
    return rows


def index_html(decl: ModelDeclaration, v_: FmiVersion) -> str:
    fmi, state = v_.prefix, v_.state_word
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(decl.model_name)}</title></head>
<body>
<h1>{html.escape(decl.model_name)}</h1>
<p>{html.escape(decl.description)}</p>
<p>FMI {v_.name} co-simulation, model identifier <code>{decl.model_identifier}</code>,
{v_.identity_name} <code>{v_.identity(decl)}</code>. The C sources are in <code>sources/</code>; a smoke
test with its reference results, and the FMU's other related files, in <code>extra/org.fmi-standard.fmi-ls-ref/</code>
(<a href="fmi-ls-ref.html">fmi-ls-ref.html</a>).</p>
{"".join(f"<p>{html.escape(v_.in_words(par))}</p>" for par in decl.documentation)}
<p>Errors and warnings are always passed to the logger; the categories
{", ".join(name for name, _ in decl.log_categories)} can be switched with {fmi}SetDebugLogging.
Any {fmi}Error moves the instance to the error state ({fmi}Reset or {fmi}SetFMU{state}
recover it).</p>
<table border="1" cellspacing="0" cellpadding="3">
<tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>start</th><th>domain</th><th>unit</th><th>description</th></tr>
{chr(10).join(_rows(decl, v_))}
</table>
</body></html>
"""
