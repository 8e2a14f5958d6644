# potamoi-server's --config file (CLI11 TOML: one `flag-name = value` per line, the flag
# names of `potamoi-server --help` without the leading "--"). Precedence: container args >
# POTAMOI_* environment > this file > built-in defaults; the image's ENTRYPOINT already
# sets --model, --listen and --metrics-listen, so those are not set here.
apiVersion: v1
kind: ConfigMap
metadata:
  name: potamoi-server
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
data:
  server.toml: |
    # Execution: 2 engine instances x 2 intra-op threads = the 4 CPUs of the pod's limit;
    # preprocessing and gRPC share them. Change together with resources in deployment.yaml.
    instances = 2
    threads-per-instance = 2
    prep-threads = 2
    warmup = true

    # Dynamic batching. The queue bounds are the "100 %" of the PotamoiQueueSaturated
    # alert (deploy/prometheus/alerts.yml): keep them in step.
    max-batch-size = 8
    max-queue-delay-us = 2000
    max-queue-size = 64
    prep-queue-size = 64

    # Drain on SIGTERM. terminationGracePeriodSeconds (30 s) = preStop sleep (5 s) +
    # this (20 s) + 5 s for the pipeline to stop and the process to exit.
    shutdown-grace-ms = 20000

    # gRPC keeps one long-lived HTTP/2 connection per client, so a ClusterIP Service
    # balances connections, not calls: after 5 min a connection is told to go away (GOAWAY),
    # so that clients open a new one for their next calls and spread over pods the
    # autoscaler added. Calls already open are never cut for it (grace INT_MAX = unlimited):
    # a vessel's GroundStream lives for hours.
    max-connection-age-ms = 300000
    max-connection-age-grace-ms = 2147483647

    # Request size: every queued request keeps its message until answered, so the memory
    # limit in deployment.yaml must hold (max-queue-size + prep-queue-size + instances x
    # max-batch-size) x this. 8 MiB takes a raw 1920 x 1080 RGB frame (6.2 MB); JPEG
    # frames are a few hundred kB.
    max-receive-message-bytes = 8388608

    log-format = "json"
    log-level = "info"

    # Power: RAPL's energy counters are root-only on current kernels, so the non-root
    # container falls back to the CPU-time model (auto).
    power-source = "auto"
    power-watts-per-core = 10.0
    power-idle-watts = 0.0
