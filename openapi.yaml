openapi: 3.0.3
info:
  title: hetuav
  version: 0.1.0
  description: >
    Secrecy precoding (S2DC) and trajectory planning for heterogeneous UAV swarms over RSMA.
    The HTTP service is not built yet; this document will describe it route by route
    (see ../shared/spec/API.md for the contract it will follow). Today it only fixes the
    error body every route will use.
paths: {}
components:
  schemas:
    Problem:
      type: object
      description: RFC 9457 problem details with a stable machine code and a JSON pointer.
      required: [type, title, status, code, detail]
      properties:
        type: {type: string, format: uri}
        title: {type: string}
        status: {type: integer, minimum: 400, maximum: 599}
        code: {type: string, example: invalid_dimension}
        detail: {type: string}
        pointer: {type: string, example: /channels/gt/1/3}
