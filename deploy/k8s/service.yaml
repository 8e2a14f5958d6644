# ClusterIP: one virtual IP for gRPC and metrics. gRPC balances per connection here
# (see max-connection-age-ms in configmap.yaml).
apiVersion: v1
kind: Service
metadata:
  name: potamoi-server
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: potamoi-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
      appProtocol: http
---
# Headless: one DNS A record per ready pod, for per-call client-side round-robin
# (potamoi-client --target dns:///potamoi-server-headless.NAMESPACE.svc:50051).
apiVersion: v1
kind: Service
metadata:
  name: potamoi-server-headless
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: potamoi-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
---
# Headless, ready or not: one A record per pod for Prometheus' dns_sd_configs
# (deploy/prometheus/prometheus.yml), so pods are scraped while loading and draining too.
apiVersion: v1
kind: Service
metadata:
  name: potamoi-server-metrics
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: potamoi-server
  ports:
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
      appProtocol: http
