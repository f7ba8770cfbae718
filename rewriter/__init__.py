"""rewriter: compensate robot and CNC programs for a calibrated robot's signature.

The pipeline: a lark grammar parses the program (:mod:`rewriter.dialects`) into
a dialect-neutral model of motion targets (:mod:`rewriter.ir`); the
signature's kinematics compute compensated commands; the edits are spliced
into the original text (:mod:`rewriter.text.edits`) so that every other byte comes
back unchanged.
"""

__version__ = "0.1.0"
