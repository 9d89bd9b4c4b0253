"""The FMU build chain, general (it knows no UUV): an FMU's interface declared once in Python
(declaration.py), turned into the FMI 2.0 and FMI 3.0 model descriptions (description2.py,
description3.py, xml_common.py), the C interface the model includes (c_interface.py) and the
documentation page (documentation.py), compiled from the C sources of fmu_src/ and zipped
reproducibly (builder.py); what differs between FMI versions is one object each (versions.py);
cross-check results in the layout of modelica/fmi-cross-check (cross_check.py). It imports nothing
of vdsiflc but its paths and version."""
