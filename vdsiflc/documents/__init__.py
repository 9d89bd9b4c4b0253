"""The documents, from data: the reproduce report, the export's README and what simulate prints
(over cosim.base.document's model, rendered as Markdown and HTML)."""
