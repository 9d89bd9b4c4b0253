"""The interfaces of the project's FMUs, one module per FMU."""

from vdsiflc.declarations.controller import CONTROLLER

ALL = {decl.model_identifier: decl for decl in (CONTROLLER,)}
