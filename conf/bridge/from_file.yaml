# Modes exported from your own FE program (see torchbuffet.structure.modal for the CSV columns).
# Usage: torchbuffet bridge=from_file bridge.modal_file=/path/to/folder_or_stem
defaults:
  - qingzhou
  - _self_
name: from_file
modal_file: ???
