# Prometheus for potamoi-server. Two ways to find daemons; keep the one that fits:
#   potamoi      fixed targets (a host or `docker run -p 9464:9464`)
#   potamoi-k8s  every potamoi-server pod, through DNS (deploy/k8s/service.yaml)
# Both jobs' names start with "potamoi", which alerts.yml and the Grafana dashboard match.
#   promtool check config deploy/prometheus/prometheus.yml
global:
  scrape_interval: 15s
  scrape_timeout: 5s
  evaluation_interval: 15s

rule_files:
  - alerts.yml

# alerting:
#   alertmanagers:
#     - static_configs:
#         - targets: ["alertmanager:9093"]

scrape_configs:
  - job_name: potamoi
    metrics_path: /metrics
    static_configs:
      - targets: ["127.0.0.1:9464"]
        labels:
          deployment: local

  # In Kubernetes: the A records of the headless Service potamoi-server-metrics
  # (deploy/k8s/service.yaml), one per pod, ready or not, so start-up and drains are seen.
  # Replace "default" with the namespace the manifests went to. (A kubernetes_sd_configs
  # job on the pods' prometheus.io/* annotations is the alternative: docs/deploy.md.)
  - job_name: potamoi-k8s
    metrics_path: /metrics
    dns_sd_configs:
      - names: ["potamoi-server-metrics.default.svc.cluster.local"]
        type: A
        port: 9464
        refresh_interval: 30s
    relabel_configs:
      - target_label: namespace
        replacement: default
