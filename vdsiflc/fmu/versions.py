"""What differs between FMI 2.0 and FMI 3.0 for the build chain, in one object per version: the
function prefix, where the builder puts the FMUs, the platform folders of the binaries, the
wrapper sources compiled in, the XML type names, the identity (GUID or instantiation token), the
model description (and, in FMI 3.0, the build description), and the words of the
documentation. Everything else in vdsiflc.fmu is written once, over an FmiVersion."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import fmpy

from cosim.base.refusal import Refusal
from vdsiflc.fmu import description2, description3
from vdsiflc.fmu.declaration import ModelDeclaration

# The FMI wrappers (fmu_src/fmi/) every model is compiled with, one per FMI version, over what they share.
SHARED_SOURCES = ("fmi/wrapper_core.c", "fmi/fmu_state.c")
WRAPPER_HEADERS = ("fmi/model.h", "fmi/wrapper_core.h", "fmi/fmu_state.h", "fmi/variable_info.h", "fmi/fmu_names.h",
                   "fmi/glibc_floor.h", "fmi/model_constants.h")


@dataclass(frozen=True)
class FmiVersion:
    number: int  # 2 or 3
    prefix: str  # of the FMI functions: fmi2, fmi3
    subdir: str  # where the builder puts this version's FMUs, below its output folder ('' = the folder)
    platforms: dict[str, str]  # 'linux', 'win64' (, 'aarch64') -> the folder under binaries/ (linux: fmpy's
    # name for this machine)
    wrapper: str  # the FMI wrapper of this version, in fmu_src/
    type_names: dict[str, str]  # a declaration's Real, Integer, Boolean -> this version's type names
    identity_name: str  # what the identity is called: GUID, instantiation token (ModelDeclaration's attribute)
    state_word: str  # how the version spells FMU state in its function names
    describe: Callable[[ModelDeclaration, list[str]], dict[str, bytes]]  # the XML files, by path in the FMU
    array_variables: bool  # a structured block declared an array is one variable (FMI 3.0 Dimension)
    renamed_calls: tuple[tuple[str, str], ...] = field(default=())  # FMI 2.0 calls in documentation -> this version's
    headers: tuple[str, ...] = ()  # the wrapper's own headers, beside WRAPPER_HEADERS
    # whether this version's wrapper offers Model Exchange for a model with continuous states
    # (FMI 2.0; FMI 3.0's waits: OMSimulator reads FMI 3.0 output dependencies as FMI 2.0 indices,
    # docs/fmus.md "Plant: Model Exchange")
    model_exchange: bool = False

    @property
    def name(self) -> str:
        return f"{self.number}.0"

    @property
    def sources(self) -> tuple[str, ...]:
        return (self.wrapper, *SHARED_SOURCES)

    def identity(self, decl: ModelDeclaration) -> str:
        return getattr(decl, self.identity_name.replace(" ", "_").lower())  # decl.guid, decl.instantiation_token

    def in_words(self, text: str) -> str:
        """Documentation written in FMI 2.0's call names, in this version's."""
        for old, new in self.renamed_calls:
            text = text.replace(old, new)
        return text


FMI2 = FmiVersion(2, "fmi2", "", {"linux": fmpy.platform, "win64": "win64"}, "fmi/fmi2_wrapper.c",
                  {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}, "GUID", "state",
                  lambda decl, c_files: {"modelDescription.xml": description2.model_description_xml(decl, c_files)},
                  False, headers=("fmi/fmi2_prefix.h",), model_exchange=True)
FMI3 = FmiVersion(3, "fmi3", "fmi3", {"linux": fmpy.platform_tuple, "win64": "x86_64-windows",
                                      "aarch64": "aarch64-linux"}, "fmi/fmi3_wrapper.c",
                  description3.FMI3_TYPES, "instantiation token", "State",
                  lambda decl, c_files: {"modelDescription.xml": description3.model_description_xml(decl),
                                         "sources/buildDescription.xml": description3.build_description_xml(decl,
                                                                                                           c_files)},
                  True, (("fmi2SetupExperiment", "fmi3EnterInitializationMode"), ("fmi2", "fmi3")))
VERSIONS = {2: FMI2, 3: FMI3}
FMI_VERSIONS = tuple(VERSIONS)


def version(number: int) -> FmiVersion:
    if number not in VERSIONS:
        raise Refusal(f"FMI version {number!r} is not one of {FMI_VERSIONS}")
    return VERSIONS[number]
