# potamoi-server: CPU-bound inference. Requests = limits (Guaranteed QoS, so the static
# CPU manager can pin whole cores); the engine threads of configmap.yaml fill the 4 CPUs.
# Probes use the kubelet's native gRPC probe (Kubernetes >= 1.24) against the standard
# grpc.health.v1 service, which reports NOT_SERVING while the model loads and warms up and
# again from the first moment of a drain.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: potamoi-server
  labels:
    app.kubernetes.io/name: potamoi-server
    app.kubernetes.io/part-of: potamoi
spec:
  # No `replicas`: hpa.yaml owns the count (2 to 10), and a `replicas` here would reset it
  # on every apply.
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: potamoi-server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: potamoi-server
        app.kubernetes.io/part-of: potamoi
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # preStop (5 s) + --shutdown-grace-ms (20 s, configmap.yaml) + 5 s to exit.
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      # Spread the replicas over nodes, so that one node's drain or loss leaves the others.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: potamoi-server
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: potamoi-server
          image: potamoi-server:0.1.0
          imagePullPolicy: IfNotPresent
          # Appended to the image's ENTRYPOINT (--model, --listen, --metrics-listen).
          args:
            - --config=/etc/potamoi/server.toml
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          resources:
            # Memory: the model and runtime (~1.3 Gi at peak: two instances running batches of
            # 8 at the shipped 576 x 1024 input; docs/deploy.md) plus every request the queues
            # can hold at --max-receive-message-bytes each (configmap.yaml: (64 + 64 + 2 x 8)
            # x 8 MiB = 1.1 Gi), with headroom; change them together.
            requests:
              cpu: "4"
              memory: 3Gi
            limits:
              cpu: "4"
              memory: 3Gi
          # Model load + warm-up: up to 5 min before liveness takes over.
          startupProbe:
            grpc:
              port: 50051
              service: potamoi.v1.Grounding
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 50051
              service: potamoi.v1.Grounding
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          # 3 x 10 s = 30 s of NOT_SERVING before a restart: longer than a whole drain, so
          # a pod that is shutting down is never killed by its liveness probe.
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            # Let endpoint controllers and load balancers drop the pod before SIGTERM
            # makes the server stop accepting calls.
            preStop:
              exec:
                command: ["sleep", "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/potamoi
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: potamoi-server
