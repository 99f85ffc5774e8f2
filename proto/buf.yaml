version: v1
lint:
  use:
    - STANDARD
  # The grpc/ protos restate gRPC's own public protocols and keep their names.
  ignore:
    - grpc
breaking:
  use:
    - FILE
