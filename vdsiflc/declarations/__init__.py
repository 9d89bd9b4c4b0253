"""The interfaces of the project's FMUs, one module per FMU."""

from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.declarations.mission import MISSION
from vdsiflc.declarations.plant import PLANT

ALL = {decl.model_identifier: decl for decl in (CONTROLLER, PLANT, MISSION)}
