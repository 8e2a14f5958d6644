# promtool test rules deploy/prometheus/alerts_test.yml
rule_files:
  - alerts.yml
evaluation_interval: 1m
tests:
  - name: down and not ready
    interval: 1m
    input_series:
      - series: 'up{job="potamoi", instance="a:9464"}'
        values: "0x5"
      - series: 'potamoi_model_ready{job="potamoi", instance="b:9464"}'
        values: "0x10"
    alert_rule_test:
      - eval_time: 3m
        alertname: PotamoiDown
        exp_alerts:
          - exp_labels: {severity: critical, job: potamoi, instance: "a:9464"}
            exp_annotations:
              summary: "potamoi-server a:9464 is down"
              description: "Prometheus has not scraped a:9464 (job potamoi) for 2 minutes."
      - eval_time: 6m
        alertname: PotamoiNotReady
        exp_alerts:
          - exp_labels: {severity: warning, job: potamoi, instance: "b:9464"}
            exp_annotations:
              summary: "potamoi-server b:9464 has not been SERVING for 5 minutes"
              description: "potamoi_model_ready is 0: the model is still loading or warming up, or the daemon is stuck draining."

  - name: errors, shedding and queue
    interval: 1m
    input_series:
      # Ground: 10/s OK, 1/s INTERNAL; stream frames: 9/s OK, 1/s RESOURCE_EXHAUSTED.
      - series: 'potamoi_requests_total{job="potamoi", instance="a:9464", method="Ground", code="OK"}'
        values: "0+600x20"
      - series: 'potamoi_requests_total{job="potamoi", instance="a:9464", method="Ground", code="INTERNAL"}'
        values: "0+60x20"
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="OK"}'
        values: "0+540x20"
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="RESOURCE_EXHAUSTED"}'
        values: "0+60x20"
      - series: 'potamoi_queue_depth{job="potamoi", instance="a:9464", stage="batch"}'
        values: "60x20"
      - series: 'potamoi_queue_depth{job="potamoi", instance="a:9464", stage="preprocess"}'
        values: "3x20"
    alert_rule_test:
      # INTERNAL is 1 of 21 inferences/s = 4.8%: below the 5% threshold.
      - eval_time: 15m
        alertname: PotamoiHighErrorRatio
        exp_alerts: []
      - eval_time: 10m
        alertname: PotamoiResourceExhausted
        exp_alerts:
          - exp_labels: {severity: warning, job: potamoi, instance: "a:9464"}
            exp_annotations:
              summary: "potamoi-server a:9464 sheds 1 requests or frames/s with RESOURCE_EXHAUSTED"
              description: "A preprocessing, batch or stream queue is full: the daemon is refusing work. Scale out, or raise the queue bounds if latency allows."
      - eval_time: 10m
        alertname: PotamoiQueueSaturated
        exp_alerts:
          - exp_labels: {severity: warning, job: potamoi, instance: "a:9464", stage: batch}
            exp_annotations:
              summary: "potamoi-server a:9464: batch queue at 60 of 64"
              description: "The batch queue has averaged above 80% of its bound for 5 minutes; requests beyond the bound get RESOURCE_EXHAUSTED. Add replicas or instances."

  - name: error ratio fires
    interval: 1m
    input_series:
      # Only stream frames, and their failure series only: 1/s DEADLINE_EXCEEDED of 5/s.
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="OK"}'
        values: "0+240x20"
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="DEADLINE_EXCEEDED"}'
        values: "0+60x20"
    alert_rule_test:
      - eval_time: 15m
        alertname: PotamoiHighErrorRatio
        exp_alerts:
          - exp_labels: {severity: critical, job: potamoi, instance: "a:9464"}
            exp_annotations:
              summary: "potamoi-server a:9464: 20% of inferences fail"
              description: "More than 5% of Ground calls and stream frames ended UNKNOWN, INTERNAL, UNAVAILABLE, DATA_LOSS or DEADLINE_EXCEEDED over 5 minutes."

  - name: error ratio ignores dropped stream frames
    interval: 1m
    input_series:
      # 4/s OK and 1/s DEADLINE_EXCEEDED of the frames that ran (20 %), and 20/s frames
      # superseded under DROP_POLICY_LATEST_ONLY (CANCELLED), which never ran.
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="OK"}'
        values: "0+240x20"
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="DEADLINE_EXCEEDED"}'
        values: "0+60x20"
      - series: 'potamoi_stream_frames_total{job="potamoi", instance="a:9464", code="CANCELLED"}'
        values: "0+1200x20"
    alert_rule_test:
      - eval_time: 15m
        alertname: PotamoiHighErrorRatio
        exp_alerts:
          - exp_labels: {severity: critical, job: potamoi, instance: "a:9464"}
            exp_annotations:
              summary: "potamoi-server a:9464: 20% of inferences fail"
              description: "More than 5% of Ground calls and stream frames ended UNKNOWN, INTERNAL, UNAVAILABLE, DATA_LOSS or DEADLINE_EXCEEDED over 5 minutes."

  - name: p99 latency
    interval: 1m
    input_series:
      # 100 calls/min: 98 under 0.25 s, 2 between 2.5 s and 5 s -> p99 in (2.5, 5].
      - series: 'potamoi_request_duration_seconds_bucket{job="potamoi", instance="a:9464", method="Ground", le="0.25"}'
        values: "0+98x20"
      - series: 'potamoi_request_duration_seconds_bucket{job="potamoi", instance="a:9464", method="Ground", le="2.5"}'
        values: "0+98x20"
      - series: 'potamoi_request_duration_seconds_bucket{job="potamoi", instance="a:9464", method="Ground", le="5"}'
        values: "0+100x20"
      - series: 'potamoi_request_duration_seconds_bucket{job="potamoi", instance="a:9464", method="Ground", le="+Inf"}'
        values: "0+100x20"
      # Streams are fast: p99 below 0.25 s.
      - series: 'potamoi_request_duration_seconds_bucket{job="potamoi", instance="a:9464", method="GroundStream", le="0.25"}'
        values: "0+100x20"
      - series: 'potamoi_request_duration_seconds_bucket{job="potamoi", instance="a:9464", method="GroundStream", le="+Inf"}'
        values: "0+100x20"
    alert_rule_test:
      - eval_time: 15m
        alertname: PotamoiHighLatencyP99
        exp_alerts:
          - exp_labels: {severity: warning, job: potamoi, instance: "a:9464", method: Ground}
            exp_annotations:
              summary: "potamoi-server a:9464: p99 Ground latency 3.75s"
              description: "The 99th percentile of end-to-end latency (per frame for GroundStream) has been above 1 s for 10 minutes."
