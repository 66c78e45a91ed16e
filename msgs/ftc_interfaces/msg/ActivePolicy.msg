# The policy the controller currently runs (published latched, on change).

# Path of the loaded policy file (ONNX), as given to SwapPolicy.
string path
# Hash of the file's content ("sha256:<hex>").
string content_hash
# Version of the observation/action contract the policy's metadata declares.
string contract_version
# When this policy became active.
builtin_interfaces/Time since
# Which controller runs: "policy" or a fallback such as "ik" or "hold".
string controller
