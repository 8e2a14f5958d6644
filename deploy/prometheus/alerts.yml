# Alert rules for potamoi-server (metric names: server/metrics/metrics.cc).
#   promtool check rules deploy/prometheus/alerts.yml
#   promtool test rules deploy/prometheus/alerts_test.yml
#
# "Inferences" below are unary Ground calls plus GroundStream frames: per-code counters of
# both (potamoi_requests_total{method="Ground"}, potamoi_stream_frames_total) appear only
# once a code has occurred, so expressions join them with `or` instead of `+`.
# Thresholds are starting points for the nano model on CPU; tune them to your SLO.
groups:
  - name: potamoi
    rules:
      - alert: PotamoiDown
        expr: up{job=~"potamoi.*"} == 0
        for: 2m
        labels:
          severity: critical
        annotations:
          summary: "potamoi-server {{ $labels.instance }} is down"
          description: "Prometheus has not scraped {{ $labels.instance }} (job {{ $labels.job }}) for 2 minutes."

      - alert: PotamoiNotReady
        expr: potamoi_model_ready{job=~"potamoi.*"} == 0
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "potamoi-server {{ $labels.instance }} has not been SERVING for 5 minutes"
          description: "potamoi_model_ready is 0: the model is still loading or warming up, or the daemon is stuck draining."

      - alert: PotamoiHighErrorRatio
        # Server-side failures only; INVALID_ARGUMENT, UNAUTHENTICATED, CANCELLED, ...
        # are the caller's, and RESOURCE_EXHAUSTED has an alert of its own.
        expr: |
          (
            sum by (job, instance) (
                rate(potamoi_requests_total{job=~"potamoi.*", method="Ground", code=~"UNKNOWN|INTERNAL|UNAVAILABLE|DATA_LOSS|DEADLINE_EXCEEDED"}[5m])
              or
                rate(potamoi_stream_frames_total{job=~"potamoi.*", code=~"UNKNOWN|INTERNAL|UNAVAILABLE|DATA_LOSS|DEADLINE_EXCEEDED"}[5m])
            )
          /
            # Frames answered CANCELLED were dropped (superseded) or given up by the
            # client: they never ran, and under DROP_POLICY_LATEST_ONLY they can be most
            # frames, which would dilute the ratio below the threshold.
            sum by (job, instance) (
                rate(potamoi_requests_total{job=~"potamoi.*", method="Ground"}[5m])
              or
                rate(potamoi_stream_frames_total{job=~"potamoi.*", code!="CANCELLED"}[5m])
            )
          ) > 0.05
        for: 10m
        labels:
          severity: critical
        annotations:
          summary: "potamoi-server {{ $labels.instance }}: {{ $value | humanizePercentage }} of inferences fail"
          description: "More than 5% of Ground calls and stream frames ended UNKNOWN, INTERNAL, UNAVAILABLE, DATA_LOSS or DEADLINE_EXCEEDED over 5 minutes."

      - alert: PotamoiHighLatencyP99
        expr: |
          histogram_quantile(0.99,
            sum by (job, instance, method, le) (
              rate(potamoi_request_duration_seconds_bucket{job=~"potamoi.*", method=~"Ground|GroundStream"}[5m])
            )
          ) > 1
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "potamoi-server {{ $labels.instance }}: p99 {{ $labels.method }} latency {{ $value | humanizeDuration }}"
          description: "The 99th percentile of end-to-end latency (per frame for GroundStream) has been above 1 s for 10 minutes."

      - alert: PotamoiQueueSaturated
        # 0.8 x the queue bound; both bounds are 64 in deploy/k8s/configmap.yaml
        # (--max-queue-size for stage="batch", --prep-queue-size for stage="preprocess").
        expr: avg_over_time(potamoi_queue_depth{job=~"potamoi.*"}[5m]) > 0.8 * 64
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "potamoi-server {{ $labels.instance }}: {{ $labels.stage }} queue at {{ $value | humanize }} of 64"
          description: "The {{ $labels.stage }} queue has averaged above 80% of its bound for 5 minutes; requests beyond the bound get RESOURCE_EXHAUSTED. Add replicas or instances."

      - alert: PotamoiResourceExhausted
        expr: |
          sum by (job, instance) (
              rate(potamoi_requests_total{job=~"potamoi.*", code="RESOURCE_EXHAUSTED"}[5m])
            or
              rate(potamoi_stream_frames_total{job=~"potamoi.*", code="RESOURCE_EXHAUSTED"}[5m])
          ) > 0.1
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "potamoi-server {{ $labels.instance }} sheds {{ $value | humanize }} requests or frames/s with RESOURCE_EXHAUSTED"
          description: "A preprocessing, batch or stream queue is full: the daemon is refusing work. Scale out, or raise the queue bounds if latency allows."
