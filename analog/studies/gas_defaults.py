"""The defaults of the gas-effects study, in a module with no imports so the command line's
parser shows them (``analog gas-effects --help``) without loading the study (numpy, the scenes'
back ends)."""

#: the built-in scene ``analog gas-effects`` runs when none is named (a supply line, orifices
#: and a chamber given by volume: every compressible effect reaches one of its elements)
DEFAULT_SCENE = "gas-supply"
